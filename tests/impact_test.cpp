// Single impacts against Hertz theory: sphere on a wall, sphere on sphere,
// restitution of the viscous law, and an oblique impact in gross sliding.

#include "helpers.hpp"

#include <catch2/catch.hpp>

using namespace crumble;
using namespace crumble::test;

namespace {

struct Measured {
    double max_overlap = 0.0, max_force = 0.0, duration = 0.0;
    Vec3 velocity_after, spin_after;
};

// Runs until the contact (the only one in the scene) has opened again.
// Start and end are interpolated between steps where the overlap crosses 0.
template <class Overlap, class Force>
Measured run_impact(Simulation& sim, std::size_t tracked, Overlap overlap, Force force) {
    Measured m;
    double prev_gap_time = 0.0, prev_overlap = overlap(sim);
    double t_start = -1.0;
    for (int s = 0; s < 200000; ++s) {
        sim.step();
        const double d = overlap(sim);
        if (d > 0.0 && t_start < 0.0) {
            // prev_overlap is the (negative) gap at the step before.
            t_start = prev_gap_time + sim.dt() * (-prev_overlap) / (d - prev_overlap);
        }
        if (t_start >= 0.0) {
            m.max_overlap = std::max(m.max_overlap, d);
            m.max_force = std::max(m.max_force, force(sim));
            if (d <= 0.0) {
                const double t_end = prev_gap_time + sim.dt() * prev_overlap / (prev_overlap - d);
                m.duration = t_end - t_start;
                m.velocity_after = sim.particles().velocity.get(tracked);
                if (sim.particles().has_spin())
                    m.spin_after = sim.particles().spin.get(tracked);
                return m;
            }
        }
        prev_overlap = d;
        prev_gap_time = sim.time();
    }
    FAIL("the contact never closed and opened");
    return m;
}

// Signed overlap of particle 0 with the floor at z = 0 (negative: the gap).
double floor_overlap(const Simulation& sim) {
    return sim.particles().radius[0] - sim.particles().position.z[0];
}

std::string wall_impact_scene(const std::string& damping, double restitution, double friction,
                              double vn, double vt, const std::string& sand = "",
                              const std::string& run = "") {
    return "[run]\nduration = 1.0\n" + run +
           (sand.empty() ? material("sand", damping, restitution, friction) : sand) +
           "[[particle]]\nmaterial = \"sand\"\nradius = 0.002\nposition = [0.0, 0.0, 0.0020005]\n"
           "velocity = [" +
           num(vt) + ", 0.0, " + num(-vn) +
           "]\n"
           "[[wall]]\nname = \"floor\"\nkind = \"plane\"\nmaterial = \"sand\"\nnormal = [0.0, 0.0, "
           "1.0]\n";
}

} // namespace

TEST_CASE("Elastic sphere-wall impact matches Hertz theory", "[impact]") {
    for (double v : {0.05, 0.2, 1.0}) {
        auto sim = simulation_from(wall_impact_scene("none", 1.0, 0.0, v, 0.0));
        const Measured m = run_impact(*sim, 0, floor_overlap,
                                      [](const Simulation& s) { return -s.wall_force(0).z; });
        const HertzImpact h = hertz_impact(sand_e_star(), 0.002, sphere_mass(0.002), v);
        INFO("v = " << v << " m/s, dt = " << sim->dt());
        CHECK(m.max_overlap == Approx(h.max_overlap).epsilon(0.005));
        CHECK(m.max_force == Approx(h.max_force).epsilon(0.005));
        CHECK(m.duration == Approx(h.duration).epsilon(0.005));
        CHECK(m.velocity_after.z == Approx(v).epsilon(1e-4)); // elastic: full rebound
    }
}

TEST_CASE("Elastic impact of two spheres of different radii matches Hertz theory", "[impact]") {
    const double r1 = 0.002, r2 = 0.0008, v = 0.3;
    const std::string scene =
        "[run]\nduration = 1.0\n" + material("sand") +
        "[[particle]]\nmaterial = \"sand\"\nradius = 0.002\nposition = [0.0, 0.0, 0.0]\n"
        "velocity = [0.0, 0.0, 0.1]\n"
        "[[particle]]\nmaterial = \"sand\"\nradius = 0.0008\nposition = [0.0, 0.0, 0.0028005]\n"
        "velocity = [0.0, 0.0, -0.2]\n";
    auto sim = simulation_from(scene);
    const auto overlap = [&](const Simulation& s) {
        const Particles& p = s.particles();
        return r1 + r2 - norm(p.position.get(1) - p.position.get(0));
    };
    const auto force = [](const Simulation& s) { return std::abs(s.particles().force.z[1]); };
    const Measured m = run_impact(*sim, 1, overlap, force);
    const double m1 = sphere_mass(r1), m2 = sphere_mass(r2);
    const HertzImpact h = hertz_impact(sand_e_star(), r1 * r2 / (r1 + r2), m1 * m2 / (m1 + m2), v);
    CHECK(m.max_overlap == Approx(h.max_overlap).epsilon(0.005));
    CHECK(m.max_force == Approx(h.max_force).epsilon(0.005));
    CHECK(m.duration == Approx(h.duration).epsilon(0.005));
    // Momentum is exchanged, not made: the total stays m1 0.1 - m2 0.2.
    const Particles& p = sim->particles();
    CHECK(m1 * p.velocity.z[0] + m2 * p.velocity.z[1] ==
          Approx(m1 * 0.1 - m2 * 0.2).epsilon(1e-12));
}

// Sand's density with a linear spring of k_n = 1e6 N/m: a 4 mm grain's
// contact with the wall lasts pi sqrt(m/k) = 29.7 us.
std::string linear_sand(double restitution) {
    return "[material.sand]\nlaw = \"linear\"\nnormal_stiffness = 1e6\ntangential_stiffness = "
           "4e5\ndensity = 2650.0\nfriction = 0.0\ndamping = \"viscous\"\nrestitution = " +
           num(restitution) + "\n";
}

// The rebound's error is the time step's: the e -> damping maps are exact
// (tests/contact_law_test.cpp). The bounds are the measured worst cases of
// e = 0.05 ... 0.9 at 0.05 and 0.5 m/s, with a margin (docs/verification.md):
// Hertz 0.71 %, 0.17 % and 0.033 % at dt_fraction 0.2, 0.05 and 0.0125. The
// linear dashpot's force jumps to c v as a contact opens and closes; the law
// weighs it by the part of the step's force window the contact lasted, which
// leaves 3.8 % at 0.05 (e = 0.05, where the steps fall badly) and 0.015 % at
// 0.0125, against 2.6 % and 1.2 % unweighted.
TEST_CASE("Restitution: both laws rebound at the requested e", "[impact]") {
    struct Case {
        const char* law;
        double fraction, bound;
    };
    const Case c = GENERATE(Case{"hertz", 0.2, 0.008}, Case{"hertz", 0.05, 0.002},
                            Case{"hertz", 0.0125, 0.0005}, Case{"linear", 0.05, 0.045},
                            Case{"linear", 0.0125, 0.0003});
    for (double e : {0.05, 0.1, 0.3, 0.5, 0.9}) {
        for (double v : {0.05, 0.5}) {
            const std::string sand = std::string(c.law) == "linear"
                                         ? linear_sand(e)
                                         : material("sand", "viscous", e, 0.0);
            auto sim = simulation_from(wall_impact_scene(
                "", 0.0, 0.0, v, 0.0, sand, "dt_fraction = " + num(c.fraction) + "\n"));
            const Measured m = run_impact(*sim, 0, floor_overlap,
                                          [](const Simulation& s) { return -s.wall_force(0).z; });
            INFO(c.law << ": e = " << e << ", v = " << v << ", dt_fraction = " << c.fraction
                       << ", rebound " << m.velocity_after.z / v);
            CHECK(std::abs(m.velocity_after.z / v / e - 1.0) < c.bound);
        }
    }
}

TEST_CASE("Linear spring: contact time and peak force of an undamped impact", "[impact]") {
    for (double v : {0.05, 0.5}) {
        auto sim = simulation_from(
            wall_impact_scene("", 0.0, 0.0, v, 0.0, linear_sand(1.0), "dt_fraction = 0.05\n"));
        const Measured m = run_impact(*sim, 0, floor_overlap,
                                      [](const Simulation& s) { return -s.wall_force(0).z; });
        const double mass = sphere_mass(0.002), k = 1e6;
        INFO("v = " << v);
        CHECK(m.duration == Approx(std::numbers::pi * std::sqrt(mass / k)).epsilon(0.002));
        CHECK(m.max_overlap == Approx(v * std::sqrt(mass / k)).epsilon(0.002));
        CHECK(m.velocity_after.z == Approx(v).epsilon(3e-4)); // 1.6e-4 measured
    }
}

TEST_CASE("Oblique impact in gross sliding: tangential impulse and spin", "[impact]") {
    const double mu = 0.3, e = 0.5, vn = 0.2, vt = 1.0, r = 0.002;
    auto sim = simulation_from(wall_impact_scene("viscous", e, mu, vn, vt));
    const Measured m =
        run_impact(*sim, 0, floor_overlap, [](const Simulation& s) { return -s.wall_force(0).z; });
    // The normal rebound actually reached, so the tangential law is checked on its own.
    const double e_measured = m.velocity_after.z / vn;
    CHECK(e_measured == Approx(e).epsilon(0.01));
    CHECK(vt - m.velocity_after.x == Approx(mu * (1.0 + e_measured) * vn).epsilon(0.01));
    // Friction along -x at the contact point below the centre turns the sphere about +y.
    CHECK(m.spin_after.y == Approx(5.0 * mu * (1.0 + e_measured) * vn / (2.0 * r)).epsilon(0.01));
    CHECK(m.spin_after.x == Approx(0.0).margin(1e-9));
}
