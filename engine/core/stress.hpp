#pragma once
// Particle stress: the average stress tensor of each particle from its
// contacts (walls included), sigma_ij = (1/V) sum_c (x_c - x_p)_i f_c,j,
// symmetrised and signed compression-positive, and its octahedral shear
// stress q (paper Eq. 1). Present only in scenes that read it, and summed
// only when something reads it (Simulation::particles_with_stress): the
// breakage check, an output, a checkpoint.

#include "engine/core/contacts.hpp"
#include "engine/core/forces.hpp"
#include "engine/core/particle_blocks.hpp"

#include <array>
#include <numbers>

namespace crumble {

struct PrincipalStresses {
    std::array<double, 3> value;   // sigma1 >= sigma2 >= sigma3, compression positive
    std::array<Vec3, 3> direction; // unit vectors, same order
};

// Eigen's 3x3 symmetric solver on particle i's stress.
PrincipalStresses principal_stresses(const Particles& p, std::size_t i);

// q from the deviatoric invariant: (1/3) sqrt(sum of squared principal
// differences) = sqrt(2 J2 / 3), with no eigen solve.
double octahedral_shear_stress(double xx, double yy, double zz, double xy, double xz, double yz);

// One particle's stress, summed contact by contact in the force sum's order
// (engine/core/forces.cpp): its pairs, the pairs it is the partner in, its wall
// contacts, its membrane contacts. Every contact adds arm sym(n (x) f), arm = R -
// overlap/2: the branch vector is -arm n for the first particle of a pair
// with force f, and +arm n for the partner with force -f; the minus of
// compression-positive cancels either sign, so both sides add the pair's
// own n and f.
struct StressSum {
    double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;

    void add(double arm, Vec3 n, Vec3 f) {
        xx += arm * n.x * f.x;
        yy += arm * n.y * f.y;
        zz += arm * n.z * f.z;
        xy += 0.5 * arm * (n.x * f.y + n.y * f.x);
        xz += 0.5 * arm * (n.x * f.z + n.z * f.x);
        yz += 0.5 * arm * (n.y * f.z + n.z * f.y);
    }
    // The average over particle i's volume, and its q, into its columns.
    void store(Particles& p, std::size_t i) const {
        const double ri = p.radius[i];
        const double inv_volume = 3.0 / (4.0 * std::numbers::pi * ri * ri * ri);
        const double v[6] = {xx * inv_volume, yy * inv_volume, zz * inv_volume,
                             xy * inv_volume, xz * inv_volume, yz * inv_volume};
        p.stress.xx[i] = v[0], p.stress.yy[i] = v[1], p.stress.zz[i] = v[2];
        p.stress.xy[i] = v[3], p.stress.xz[i] = v[4], p.stress.yz[i] = v[5];
        p.octahedral_shear[i] = octahedral_shear_stress(v[0], v[1], v[2], v[3], v[4], v[5]);
    }
};

// Every particle's stress and q from the loads of the last force evaluation
// (pair load lines, wall and membrane contacts), which must be current. The
// SIMD kernel (four doubles a register) and the scalar reference give the
// same bits.
void sum_particle_stress(Particles& p, const PairList& pairs, const PairContacts& pair_contacts,
                         const WallPairList& wall_pairs, const ContactColumns& wall_contacts,
                         BoundaryContacts membrane, std::size_t first, std::size_t last,
                         ForceKernel kernel = ForceKernel::simd);
void sum_particle_stress(const ParticleBlocks& blocks, Particles& p, const PairList& pairs,
                         const PairContacts& pair_contacts, const WallPairList& wall_pairs,
                         const ContactColumns& wall_contacts, BoundaryContacts membrane = {},
                         ForceKernel kernel = ForceKernel::simd);

} // namespace crumble
