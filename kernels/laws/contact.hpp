#pragma once
// What every contact law (kernels/laws/*.hpp) takes and gives, and the parts
// of the tangential spring that do not depend on the law.
//
// A law is a struct of static members (HertzMindlin is the model):
//   name                       the scene's `[material.NAME] law = "..."`
//   valid_overlap              the largest overlap, as a fraction of the
//                              smaller radius, at which its assumptions hold
//   ConstantsT<T>, Constants   one material pair's constants, for a lane type T
//   pair(a, b, restitution)    those constants from two materials
//   lanes<T>(pair, uniform)    a batch of constants, lane l's from *pair[l]
//   evaluate(c, state, shear, dt)    the force, advancing the spring
//   normal_stiffness, tangential_stiffness, stored_energy(c, r_eff, overlap)
//   overlap_storing(c, r_eff, energy) stored_energy's inverse in the overlap
//   critical_step(material, radius, density, mass)  the time scale that
//                              run.dt_fraction scales,
//   critical_step_name         and its name in messages
// and is registered in engine/core/contact_laws.hpp.

#include "kernels/lanes.hpp"
#include "kernels/vec3.hpp"

#include <cstdint>
#include <string>
#include <type_traits>

namespace crumble {

enum class Damping { none, viscous, local };

// A material as the laws read it; each law uses its own elastic keys.
struct MaterialDef {
    std::string name;
    std::uint32_t law = 0;             // index in ContactLaws (engine/core/contact_laws.hpp)
    double shear_modulus = 0.0;        // G, Pa (Hertz)
    double poisson = 0.0;              // nu (Hertz)
    double normal_stiffness = 0.0;     // N/m (linear)
    double tangential_stiffness = 0.0; // N/m (linear)
    double density = 0.0;              // kg/m^3
    double friction = 0.0;             // mu
    Damping damping = Damping::none;
    double restitution = 0.5;   // e, for viscous damping
    double local_damping = 0.7; // alpha, for local damping

    double youngs_modulus() const { return 2.0 * shear_modulus * (1.0 + poisson); }
};

// Everything a law needs to know about one touching contact this step.
template <class T> struct ContactStateT {
    Vec3T<T> normal; // unit normal pointing from the partner (or wall) to the particle
    T overlap;       // delta > 0 (0 gives zero force, for the idle lanes of a batch)
    T r_eff;         // R*
    T m_eff;         // m*; 0 where no pair damps viscously (no law reads it then)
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

// Rotates the tangential spring `shear` (a displacement, kept for the whole
// life of the contact) into the current tangent plane, keeping its length,
// then advances it by one step dt of the mid-step sliding velocity: the
// contact plane turns as the particles roll around each other. A spring
// along the normal (or none) leaves nothing in the plane.
template <class T>
inline void advance_spring(Vec3T<T>& shear, const Vec3T<T>& n, const Vec3T<T>& v_mid,
                           std::type_identity_t<T> dt) {
    using std::sqrt;
    const T len2 = dot(shear, shear);
    const Vec3T<T> projected = shear - dot(shear, n) * n;
    const T p2 = dot(projected, projected);
    shear = select(p2 > T(0), projected * sqrt(len2 / p2), Vec3T<T>{});
    shear += dt * (v_mid - dot(v_mid, n) * n);
}

// Gross sliding: when the tangential force ft (damping included) exceeds
// the Coulomb limit, it is put on the limit and the spring of stiffness kt
// truncated to carry that force by itself. (Truncating it to "limit minus
// damping" instead can leave it pushing the sliding way when the damping is
// large.)
template <class T>
inline void coulomb_slip(Vec3T<T>& ft, Vec3T<T>& shear, const T& kt, const T& limit) {
    using std::sqrt;
    const T ft2 = dot(ft, ft);
    const auto sliding = ft2 > limit * limit;
    ft *= select(sliding, limit / sqrt(ft2), T(1.0));
    shear = select(sliding, (T(-1.0) / kt) * ft, shear);
}

// A batch of one of a law's pair constants, `field(*pair[l])` in lane l:
// one broadcast of pair[0]'s when every lane has the same pair (`uniform`).
template <class T, class C, class Field>
inline T lane_field(const C* const* pair, bool uniform, Field field) {
    using L = Lanes<T>;
    if (uniform || L::width == 1)
        return T(field(*pair[0]));
    alignas(64) double v[L::width];
    for (std::size_t l = 0; l < L::width; ++l)
        v[l] = field(*pair[l]);
    return L::load(v);
}

} // namespace crumble
