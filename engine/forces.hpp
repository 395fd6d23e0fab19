#pragma once
// The force stages of one step. Each is a parallel loop over independent
// entries that writes only its own entries, so none needs atomics. They run
// over the step's particle blocks; a pair goes with its first particle, a
// wall contact with its particle.

#include "engine/contacts.hpp"
#include "engine/materials.hpp"
#include "engine/particle_blocks.hpp"
#include "engine/walls.hpp"

#include <vector>

namespace crumble {

// How the pair stage runs: the xsimd kernel over batches of pairs, or the
// scalar reference loop (the same code, one pair a lane), kept selectable so
// that tests and `crumble bench` can compare the two in one process.
enum class ForceKernel { simd, scalar };

// Hertz–Mindlin on every candidate sphere pair; `dt` advances the springs
// (0 evaluates forces without advancing them, as for the initial state).
void compute_pair_forces(const ParticleBlocks& blocks, const Particles& p,
                         const MaterialTable& materials, const PairList& pairs,
                         ContactColumns& contacts, double dt,
                         ForceKernel kernel = ForceKernel::simd);

// What the particles do to each wall: the total force it receives, and the
// summed normal tangent stiffness of its contacts (what a servo needs).
struct WallLoad {
    Vec3 force;
    double normal_load = 0.0; // N, the sum of its contacts' normal forces (pressure x area)
    double stiffness = 0.0;   // N/m
};

// Hertz–Mindlin on every candidate sphere–wall pair, and each wall's load
// (summed in a fixed order).
void compute_wall_forces(const ParticleBlocks& blocks, const Particles& p,
                         const MaterialTable& materials, const std::vector<WallDef>& walls,
                         const WallPairList& wall_pairs, ContactColumns& contacts, double dt,
                         std::vector<WallLoad>& wall_load);

// Per particle: gravity plus its contacts' forces and moments, then local
// damping for materials that use it.
void sum_particle_forces(const ParticleBlocks& blocks, Particles& p, const MaterialTable& materials,
                         const PairList& pairs, const ContactColumns& pair_contacts,
                         const WallPairList& wall_pairs, const ContactColumns& wall_contacts,
                         Vec3 gravity, BoundaryContacts membrane = {});

} // namespace crumble
