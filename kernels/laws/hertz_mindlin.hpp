#pragma once
// Hertz–Mindlin: Hertz's normal force, Mindlin's no-slip tangential spring
// with Coulomb friction, and viscous damping of both that scales with the
// contact's stiffness (Tsuji et al. 1992), so that the restitution does not
// depend on the impact speed. The crumble default (`law = "hertz"`).

#include "kernels/laws/contact.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

namespace crumble {

struct HertzMindlin {
    static constexpr const char* name = "hertz";
    // Hertz's theory is one of small strain; past 5 % of the smaller radius
    // the contact patch is no longer small against the sphere.
    static constexpr double valid_overlap = 0.05;
    static constexpr const char* critical_step_name = "Rayleigh time";

    template <class T> struct ConstantsT {
        T e_star = T(0);   // effective Young's modulus E*
        T g_star = T(0);   // effective shear modulus G*
        T friction = T(0); // Coulomb coefficient mu
        // The damping coefficient over sqrt(S m*), S being the contact's
        // stiffness; zero without viscous damping (restitution_damping).
        T viscous = T(0);
    };
    using Constants = ConstantsT<double>;

    // A pair of materials; `restitution` empty or 1 for no viscous damping.
    static Constants pair(const MaterialDef& a, const MaterialDef& b,
                          std::optional<double> restitution) {
        Constants c;
        c.e_star = 1.0 / ((1.0 - a.poisson * a.poisson) / a.youngs_modulus() +
                          (1.0 - b.poisson * b.poisson) / b.youngs_modulus());
        c.g_star = 1.0 / (2.0 * (2.0 - a.poisson) * (1.0 + a.poisson) / a.youngs_modulus() +
                          2.0 * (2.0 - b.poisson) * (1.0 + b.poisson) / b.youngs_modulus());
        c.friction = std::min(a.friction, b.friction);
        c.viscous = restitution && *restitution < 1.0 ? restitution_damping(*restitution) : 0.0;
        return c;
    }

    template <class T> static ConstantsT<T> lanes(const Constants* const* pair, bool uniform) {
        return {lane_field<T>(pair, uniform, [](const Constants& c) { return c.e_star; }),
                lane_field<T>(pair, uniform, [](const Constants& c) { return c.g_star; }),
                lane_field<T>(pair, uniform, [](const Constants& c) { return c.friction; }),
                lane_field<T>(pair, uniform, [](const Constants& c) { return c.viscous; })};
    }

    // The force, advancing the tangential spring by one step dt (0 evaluates
    // without advancing it). T is a scalar or an xsimd batch: the branches
    // of the law are selects, so a batch of contacts takes both and keeps
    // each lane's own.
    template <class T>
    static ContactForceT<T> evaluate(const ConstantsT<T>& c, const ContactStateT<T>& s,
                                     Vec3T<T>& shear, std::type_identity_t<T> dt) {
        using std::sqrt;
        const Vec3T<T> n = s.normal;
        const T sqrt_rd = sqrt(s.r_eff * s.overlap);

        const T vn = dot(s.v_end, n);
        const T fn_elastic = T(4.0 / 3.0) * c.e_star * sqrt_rd * s.overlap;
        // Without viscous damping in any lane (local damping, the paper's)
        // its two roots are not taken: adding its zero changes no bit.
        const bool damped = Lanes<T>::any(c.viscous != T(0));
        T fn = fn_elastic;
        if (damped) {
            const T stiffness_n = T(2.0) * c.e_star * sqrt_rd; // S_n
            fn = fn_elastic + c.viscous * sqrt(stiffness_n * s.m_eff) * vn;
        }

        // Frictionless in every lane (the membrane's contacts): the Coulomb
        // limit is zero, so the spring would be truncated to carry nothing.
        if (!Lanes<T>::any(c.friction != T(0))) {
            shear = Vec3T<T>{};
            return {fn * n, fn};
        }
        advance_spring(shear, n, s.v_mid, dt);
        const T kt = T(8.0) * c.g_star * sqrt_rd; // Mindlin no-slip stiffness, also S_t
        Vec3T<T> ft = -kt * shear;
        if (damped)
            ft = ft + c.viscous * sqrt(kt * s.m_eff) * (s.v_end - vn * n);
        // The Coulomb limit is set by the Hertz force alone, as PFC writes it. The damped total
        // turns tensile just before separation, and its positive part overestimates the normal
        // impulse by 3 % at e = 0.5; the elastic part integrates to (1 + e) m v_n
        // (docs/verification.md).
        coulomb_slip(ft, shear, kt, c.friction * fn_elastic);
        return {fn * n + ft, fn};
    }

    // dF_n/d(delta), the servo's and the stability monitor's stiffness.
    static double normal_stiffness(const Constants& c, double r_eff, double overlap) {
        return 2.0 * c.e_star * std::sqrt(r_eff * overlap);
    }
    static double tangential_stiffness(const Constants& c, double r_eff, double overlap) {
        return 8.0 * c.g_star * std::sqrt(r_eff * overlap);
    }
    // The integral of F_n d(delta). delta^2.5 as delta^2 sqrt(delta): the
    // energy check sums it over every contact, and pow took 5 % of the
    // settled bed's run (docs/performance.md, session 18).
    static double stored_energy(const Constants& c, double r_eff, double overlap) {
        return (8.0 / 15.0) * c.e_star * std::sqrt(r_eff) *
               (overlap * overlap * std::sqrt(overlap));
    }
    static double overlap_storing(const Constants& c, double r_eff, double energy) {
        return std::pow(15.0 * energy / (8.0 * c.e_star * std::sqrt(r_eff)), 0.4);
    }
    // The Rayleigh time of the sphere: pi R sqrt(rho/G) / (0.1631 nu + 0.8766).
    static double critical_step(const MaterialDef& m, double radius, double density, double) {
        const double pi = 3.14159265358979323846;
        return pi * radius * std::sqrt(density / m.shear_modulus) / (0.1631 * m.poisson + 0.8766);
    }

    // The damping whose normal impact rebounds at `e` (0 < e < 1): the
    // linear spring's map beta = ln e / sqrt(ln^2 e + pi^2), scaled by
    // 2 sqrt(5/6). For this damping, growing as delta^(1/4) with the
    // stiffness, the map holds at every e: the contact's equation in units
    // of the impact, integrated by tests/contact_law_test.cpp, rebounds
    // within 1e-6 of e from 0.05 to 0.99.
    static double restitution_damping(double e) {
        const double ln_e = std::log(e);
        const double pi = 3.14159265358979323846;
        return 2.0 * std::sqrt(5.0 / 6.0) * ln_e / std::sqrt(ln_e * ln_e + pi * pi);
    }
};

} // namespace crumble
