#pragma once
// Velocity Verlet for translation and rotation of spheres: a half kick and a
// drift before the forces, a half kick after. Forces that depend on velocity
// (damping, the tangential spring increment) see the half-step velocity.

#include "engine/particle_blocks.hpp"
#include "engine/particles.hpp"

namespace crumble {

// Particles first ... last - 1, for steps that fuse stages per block.
void kick_and_drift(Particles& p, std::size_t first, std::size_t last, double dt);
void kick(Particles& p, std::size_t first, std::size_t last, double dt);
// Every particle, one parallel loop over the blocks.
void kick_and_drift(const ParticleBlocks& blocks, Particles& p, double dt);

} // namespace crumble
