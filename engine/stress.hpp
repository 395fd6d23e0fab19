#pragma once
// Stress accumulation: the average stress tensor of each particle from its
// contacts (walls included), sigma_ij = (1/V) sum_c (x_c - x_p)_i f_c,j,
// symmetrised and signed compression-positive, and its octahedral shear
// stress q (paper Eq. 1). Present only in scenes that read it.

#include "engine/contacts.hpp"
#include "engine/forces.hpp"
#include "engine/particle_blocks.hpp"

#include <array>

namespace crumble {

// Particles first ... last - 1; the pairs' forces come from the pair stage's loads.
void accumulate_stress(Particles& p, const PairList& pairs, const PairPacking& pair_loads,
                       const WallPairList& wall_pairs, const ContactColumns& wall_contacts,
                       BoundaryContacts membrane, std::size_t first, std::size_t last);
// Every particle, one parallel loop over the blocks.
void accumulate_stress(const ParticleBlocks& blocks, Particles& p, const PairList& pairs,
                       const PairPacking& pair_loads, const WallPairList& wall_pairs,
                       const ContactColumns& wall_contacts, BoundaryContacts membrane = {});

struct PrincipalStresses {
    std::array<double, 3> value;   // sigma1 >= sigma2 >= sigma3, compression positive
    std::array<Vec3, 3> direction; // unit vectors, same order
};

// Eigen's 3x3 symmetric solver on particle i's stress.
PrincipalStresses principal_stresses(const Particles& p, std::size_t i);

// q from the deviatoric invariant: (1/3) sqrt(sum of squared principal
// differences) = sqrt(2 J2 / 3), with no eigen solve.
double octahedral_shear_stress(double xx, double yy, double zz, double xy, double xz, double yz);

} // namespace crumble
