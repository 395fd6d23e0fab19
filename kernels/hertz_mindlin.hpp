#pragma once
// Hertz–Mindlin contact law (SPEC §2), written once as a value-type evaluator:
// explicit inputs, explicit outputs, no access to anything else. The pair
// stage (sphere–sphere) and the wall stage (sphere–wall) both call it.

#include "kernels/vec3.hpp"

#include <algorithm>
#include <cmath>

namespace crumble {

// Constants of one material pair, precomputed once per scene (engine/materials).
struct ContactConstants {
    double e_star = 0.0;   // effective Young's modulus E*
    double g_star = 0.0;   // effective shear modulus G*
    double friction = 0.0; // Coulomb coefficient mu
    // 2 sqrt(5/6) beta with beta = ln e / sqrt(ln^2 e + pi^2); zero without viscous damping.
    double viscous = 0.0;
};

// Everything the law needs to know about one touching contact this step.
struct ContactState {
    Vec3 normal;    // unit normal pointing from the partner (or wall) to the particle
    double overlap; // delta > 0
    double r_eff;   // R*
    double m_eff;   // m*
    // Velocity of the particle's contact point relative to the partner's, at
    // mid-step (it moves the spring) and predicted at the end of the step (it
    // sets the damping, which must see the velocity at the time of the force).
    Vec3 v_mid;
    Vec3 v_end;
};

struct ContactForce {
    Vec3 force;          // on the particle (the partner receives -force)
    double normal_force; // signed magnitude along the normal, damping included
};

// beta of the viscous law from a coefficient of restitution, scaled by 2 sqrt(5/6).
inline double viscous_factor(double restitution) {
    const double ln_e = std::log(restitution);
    const double pi = 3.14159265358979323846;
    return 2.0 * std::sqrt(5.0 / 6.0) * ln_e / std::sqrt(ln_e * ln_e + pi * pi);
}

// Evaluates the force and advances the tangential spring `shear` (a
// displacement, kept for the whole life of the contact) by one step dt.
inline ContactForce hertz_mindlin(const ContactConstants& c, const ContactState& s, Vec3& shear,
                                  double dt) {
    const Vec3 n = s.normal;
    const double sqrt_rd = std::sqrt(s.r_eff * s.overlap);

    const double vn = dot(s.v_end, n);
    const double stiffness_n = 2.0 * c.e_star * sqrt_rd; // S_n
    const double fn_elastic = (4.0 / 3.0) * c.e_star * sqrt_rd * s.overlap;
    const double fn = fn_elastic + c.viscous * std::sqrt(stiffness_n * s.m_eff) * vn;

    // Rotate the spring into the current tangent plane, keeping its length:
    // the contact plane turns as the particles roll around each other.
    const double len2 = dot(shear, shear);
    if (len2 > 0.0) {
        Vec3 projected = shear - dot(shear, n) * n;
        const double p2 = dot(projected, projected);
        shear = p2 > 0.0 ? projected * std::sqrt(len2 / p2) : Vec3{};
    }
    shear += dt * (s.v_mid - dot(s.v_mid, n) * n);

    const double kt = 8.0 * c.g_star * sqrt_rd; // Mindlin no-slip stiffness, also S_t
    const Vec3 damping = c.viscous * std::sqrt(kt * s.m_eff) * (s.v_end - vn * n);
    Vec3 ft = -kt * shear + damping;
    // The Coulomb limit is set by the Hertz force alone, as SPEC §2 and PFC
    // write it. The damped total turns tensile just before separation, and its
    // positive part overestimates the normal impulse by 3 % at e = 0.5; the
    // elastic part integrates to (1 + e) m v_n (docs/verification.md).
    const double limit = c.friction * fn_elastic;
    const double ft2 = dot(ft, ft);
    if (ft2 > limit * limit) {
        // Gross sliding: the whole tangential force, damping included, sits on
        // the Coulomb limit, and the spring is truncated to carry that force by
        // itself. (Truncating it to "limit minus damping" instead can leave it
        // pushing the sliding way when the damping is large.)
        ft *= limit / std::sqrt(ft2);
        shear = (-1.0 / kt) * ft;
    }
    return {fn * n + ft, fn};
}

// Elastic energy stored in a Hertz contact: integral of F_n d(delta).
inline double hertz_energy(double e_star, double r_eff, double overlap) {
    return (8.0 / 15.0) * e_star * std::sqrt(r_eff) * std::pow(overlap, 2.5);
}

} // namespace crumble
