#pragma once
// The linear spring–dashpot with Coulomb friction (Cundall & Strack 1979):
// constant normal and tangential stiffnesses, and a dashpot on each whose
// damping ratio gives the requested restitution exactly
// (`law = "linear"`).

#include "kernels/laws/contact.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

namespace crumble {

struct LinearSpring {
    static constexpr const char* name = "linear";
    // A linear spring stands for the grains' stiffness only while the
    // overlap is a small part of the grain: past 10 % of the smaller radius
    // the stiffness chosen is too low for the loads.
    static constexpr double valid_overlap = 0.10;
    static constexpr const char* critical_step_name = "spring time sqrt(m/k_n)";

    template <class T> struct ConstantsT {
        T normal_stiffness = T(0);     // k_n, N/m
        T tangential_stiffness = T(0); // k_t, N/m
        T friction = T(0);             // mu
        // Twice the damping ratio, negative: the dashpots are
        // viscous sqrt(k m*); zero without viscous damping.
        T viscous = T(0);
    };
    using Constants = ConstantsT<double>;

    // Two materials' stiffnesses combine as springs in series, scaled so
    // that a material against itself keeps its own: 2 k_a k_b / (k_a + k_b).
    static Constants pair(const MaterialDef& a, const MaterialDef& b,
                          std::optional<double> restitution) {
        const auto series = [](double ka, double kb) { return 2.0 * ka * kb / (ka + kb); };
        Constants c;
        c.normal_stiffness = series(a.normal_stiffness, b.normal_stiffness);
        c.tangential_stiffness = series(a.tangential_stiffness, b.tangential_stiffness);
        c.friction = std::min(a.friction, b.friction);
        c.viscous = restitution && *restitution < 1.0 ? restitution_damping(*restitution) : 0.0;
        return c;
    }

    template <class T> static ConstantsT<T> lanes(const Constants* const* pair, bool uniform) {
        return {
            lane_field<T>(pair, uniform, [](const Constants& c) { return c.normal_stiffness; }),
            lane_field<T>(pair, uniform, [](const Constants& c) { return c.tangential_stiffness; }),
            lane_field<T>(pair, uniform, [](const Constants& c) { return c.friction; }),
            lane_field<T>(pair, uniform, [](const Constants& c) { return c.viscous; })};
    }

    template <class T>
    static ContactForceT<T> evaluate(const ConstantsT<T>& c, const ContactStateT<T>& s,
                                     Vec3T<T>& shear, std::type_identity_t<T> dt) {
        using std::abs;
        using std::sqrt;
        const Vec3T<T> n = s.normal;
        const T vn = dot(s.v_end, n);
        const T fn_elastic = c.normal_stiffness * s.overlap;
        // The dashpot's force jumps to c v_n where a contact opens or closes.
        // A step's force acts over the window of half a step either side of
        // it; in the step where the overlap is less than one step's travel
        // (the first, or the last), the contact lasted `part` of a step
        // before it, or will after, and the step before (or after) saw no
        // force: half a step plus `part` of the dashpot's impulse is the
        // contact's. Unweighted, the rebound's error stays first order in dt
        // (docs/verification.md).
        // As in HertzMindlin, no dashpot is computed where no lane has one.
        const bool damped = Lanes<T>::any(c.viscous != T(0));
        T fn = fn_elastic;
        if (damped) {
            const T part = s.overlap / (abs(dot(s.v_mid, n)) * dt + T(1e-300));
            const T lasted = select(part < T(1), part + T(0.5), T(1));
            fn = fn_elastic + lasted * c.viscous * sqrt(c.normal_stiffness * s.m_eff) * vn;
        }

        // An idle lane (zero overlap) has no force, as the Hertz law gives.
        const auto idle = !(s.overlap > T(0));
        // As in HertzMindlin: frictionless in every lane, no spring.
        if (!Lanes<T>::any(c.friction != T(0))) {
            shear = Vec3T<T>{};
            return {select(idle, Vec3T<T>{}, fn * n), select(idle, T(0), fn)};
        }
        advance_spring(shear, n, s.v_mid, dt);
        const T kt = c.tangential_stiffness;
        Vec3T<T> ft = -kt * shear;
        if (damped)
            ft = ft + c.viscous * sqrt(kt * s.m_eff) * (s.v_end - vn * n);
        // As in HertzMindlin: the elastic normal force sets the Coulomb limit.
        coulomb_slip(ft, shear, kt, c.friction * fn_elastic);
        return {select(idle, Vec3T<T>{}, fn * n + ft), select(idle, T(0), fn)};
    }

    static double normal_stiffness(const Constants& c, double, double) {
        return c.normal_stiffness;
    }
    static double tangential_stiffness(const Constants& c, double, double) {
        return c.tangential_stiffness;
    }
    static double stored_energy(const Constants& c, double, double overlap) {
        return 0.5 * c.normal_stiffness * overlap * overlap;
    }
    static double overlap_storing(const Constants& c, double, double energy) {
        return std::sqrt(2.0 * energy / c.normal_stiffness);
    }
    // 1/omega of the grain on one spring of its own material, sqrt(m / k_n):
    // the leapfrog is stable below 2 sqrt(m*/k) a contact, and a contact of
    // two such grains lasts pi sqrt(m / 2 k_n), 11 steps at dt_fraction 0.2.
    static double critical_step(const MaterialDef& m, double, double, double mass) {
        return std::sqrt(mass / m.normal_stiffness);
    }

    // The damping ratio zeta of a dashpot whose impact rebounds at e:
    // e = exp(-pi zeta / sqrt(1 - zeta^2)); `viscous` is -2 zeta.
    static double restitution_damping(double e) {
        const double ln_e = std::log(e);
        const double pi = 3.14159265358979323846;
        return 2.0 * ln_e / std::sqrt(ln_e * ln_e + pi * pi);
    }
};

} // namespace crumble
