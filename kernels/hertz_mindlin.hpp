#pragma once
// Hertz–Mindlin contact law, written once as a value-type evaluator:
// explicit inputs, explicit outputs, no access to anything else. The pair
// stage (sphere–sphere) and the wall stage (sphere–wall) both call it.

#include "kernels/lanes.hpp"
#include "kernels/vec3.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>

namespace crumble {

// Constants of one material pair, precomputed once per scene (engine/materials).
template <class T> struct ContactConstantsT {
    T e_star = T(0);   // effective Young's modulus E*
    T g_star = T(0);   // effective shear modulus G*
    T friction = T(0); // Coulomb coefficient mu
    // 2 sqrt(5/6) beta with beta = ln e / sqrt(ln^2 e + pi^2); zero without viscous damping.
    T viscous = T(0);
};
using ContactConstants = ContactConstantsT<double>;

// Everything the law needs to know about one touching contact this step.
template <class T> struct ContactStateT {
    Vec3T<T> normal; // unit normal pointing from the partner (or wall) to the particle
    T overlap;       // delta > 0 (0 gives zero force, for the idle lanes of a batch)
    T r_eff;         // R*
    T m_eff;         // m*
    // Velocity of the particle's contact point relative to the partner's, at
    // mid-step (it moves the spring) and predicted at the end of the step (it
    // sets the damping, which must see the velocity at the time of the force).
    Vec3T<T> v_mid;
    Vec3T<T> v_end;
};
using ContactState = ContactStateT<double>;

template <class T> struct ContactForceT {
    Vec3T<T> force; // on the particle (the partner receives -force)
    T normal_force; // signed magnitude along the normal, damping included
};
using ContactForce = ContactForceT<double>;

// beta of the viscous law from a coefficient of restitution, scaled by 2 sqrt(5/6).
inline double viscous_factor(double restitution) {
    const double ln_e = std::log(restitution);
    const double pi = 3.14159265358979323846;
    return 2.0 * std::sqrt(5.0 / 6.0) * ln_e / std::sqrt(ln_e * ln_e + pi * pi);
}

// Evaluates the force and advances the tangential spring `shear` (a
// displacement, kept for the whole life of the contact) by one step dt.
// T is a scalar or an xsimd batch: the two branches of the law are selects,
// so a batch of contacts takes both and keeps each lane's own.
template <class T>
inline ContactForceT<T> hertz_mindlin(const ContactConstantsT<T>& c, const ContactStateT<T>& s,
                                      Vec3T<T>& shear, std::type_identity_t<T> dt) {
    using std::sqrt;
    const Vec3T<T> n = s.normal;
    const T sqrt_rd = sqrt(s.r_eff * s.overlap);

    const T vn = dot(s.v_end, n);
    const T stiffness_n = T(2.0) * c.e_star * sqrt_rd; // S_n
    const T fn_elastic = T(4.0 / 3.0) * c.e_star * sqrt_rd * s.overlap;
    const T fn = fn_elastic + c.viscous * sqrt(stiffness_n * s.m_eff) * vn;

    // Rotate the spring into the current tangent plane, keeping its length:
    // the contact plane turns as the particles roll around each other. A
    // spring along the normal (or none) leaves nothing in the plane.
    const T len2 = dot(shear, shear);
    const Vec3T<T> projected = shear - dot(shear, n) * n;
    const T p2 = dot(projected, projected);
    shear = select(p2 > T(0), projected * sqrt(len2 / p2), Vec3T<T>{});
    shear += dt * (s.v_mid - dot(s.v_mid, n) * n);

    const T kt = T(8.0) * c.g_star * sqrt_rd; // Mindlin no-slip stiffness, also S_t
    const Vec3T<T> damping = c.viscous * sqrt(kt * s.m_eff) * (s.v_end - vn * n);
    Vec3T<T> ft = -kt * shear + damping;
    // The Coulomb limit is set by the Hertz force alone, as PFC writes it. The damped total turns
    // tensile just before separation, and its positive part overestimates the normal impulse by 3 %
    // at e = 0.5; the elastic part integrates to (1 + e) m v_n (docs/verification.md).
    const T limit = c.friction * fn_elastic;
    const T ft2 = dot(ft, ft);
    // Gross sliding: the whole tangential force, damping included, sits on
    // the Coulomb limit, and the spring is truncated to carry that force by
    // itself. (Truncating it to "limit minus damping" instead can leave it
    // pushing the sliding way when the damping is large.)
    const auto sliding = ft2 > limit * limit;
    ft *= select(sliding, limit / sqrt(ft2), T(1.0));
    shear = select(sliding, (T(-1.0) / kt) * ft, shear);
    return {fn * n + ft, fn};
}

// Elastic energy stored in a Hertz contact: integral of F_n d(delta).
inline double hertz_energy(double e_star, double r_eff, double overlap) {
    return (8.0 / 15.0) * e_star * std::sqrt(r_eff) * std::pow(overlap, 2.5);
}

} // namespace crumble
