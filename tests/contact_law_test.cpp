// The Hertz–Mindlin evaluator on its own: force values, stiffness, slip.

#include "helpers.hpp"
#include "kernels/laws/hertz_mindlin.hpp"
#include "kernels/laws/linear_spring.hpp"

#include <catch2/catch.hpp>

using namespace crumble;

namespace {

HertzMindlin::Constants sand_pair(double friction = 0.5, double viscous = 0.0) {
    const double e = 70e9, nu = 0.25;
    HertzMindlin::Constants c;
    c.e_star = 1.0 / (2.0 * (1.0 - nu * nu) / e);
    c.g_star = 1.0 / (2.0 * 2.0 * (2.0 - nu) * (1.0 + nu) / e);
    c.friction = friction;
    c.viscous = viscous;
    return c;
}

} // namespace

TEST_CASE("Hertz normal force is (4/3) E* sqrt(R*) delta^(3/2)", "[contact]") {
    const HertzMindlin::Constants c = sand_pair();
    for (double delta : {1e-9, 1e-7, 4e-6, 1e-5}) {
        Vec3 shear{};
        const ContactState s{{0, 0, 1}, delta, 1e-3, 1e-4, {}, {}};
        const ContactForce f = HertzMindlin::evaluate(c, s, shear, 1e-7);
        const double expected = 4.0 / 3.0 * c.e_star * std::sqrt(1e-3) * std::pow(delta, 1.5);
        CHECK(f.force.z == Approx(expected).epsilon(1e-12));
        CHECK(f.force.x == 0.0);
        CHECK(f.normal_force == Approx(expected).epsilon(1e-12));
    }
}

TEST_CASE("Mindlin spring: stiffness 8 G* sqrt(R* delta) below the Coulomb limit", "[contact]") {
    const HertzMindlin::Constants c = sand_pair(0.5);
    const double delta = 4e-6, r = 1e-3, dt = 1e-8;
    Vec3 shear{};
    const ContactState s{{0, 0, 1}, delta, r, 1e-4, {1e-3, 0, 0}, {1e-3, 0, 0}};
    const ContactForce f = HertzMindlin::evaluate(c, s, shear, dt);
    CHECK(shear.x == Approx(1e-11));
    CHECK(f.force.x == Approx(-8.0 * c.g_star * std::sqrt(r * delta) * 1e-11).epsilon(1e-12));
}

TEST_CASE("Coulomb limit truncates the spring while sliding", "[contact]") {
    const HertzMindlin::Constants c = sand_pair(0.3);
    const double delta = 4e-6, r = 1e-3;
    Vec3 shear{1e-3, 0, 0}; // far beyond the elastic range
    const ContactState s{{0, 0, 1}, delta, r, 1e-4, {0.5, 0, 0}, {0.5, 0, 0}};
    const ContactForce f = HertzMindlin::evaluate(c, s, shear, 1e-8);
    const double fn = f.normal_force;
    CHECK(std::hypot(f.force.x, f.force.y) == Approx(0.3 * fn).epsilon(1e-12));
    CHECK(f.force.x < 0.0);
    // The truncated spring holds exactly the limit force.
    CHECK(8.0 * c.g_star * std::sqrt(r * delta) * shear.x == Approx(0.3 * fn).epsilon(1e-12));
}

TEST_CASE("The spring turns with the contact plane and keeps its length", "[contact]") {
    const HertzMindlin::Constants c = sand_pair(0.5);
    Vec3 shear{1e-9, 0, 0};
    const double a = 0.1; // the normal tilts by 0.1 rad about y
    const ContactState s{{std::sin(a), 0, std::cos(a)}, 4e-6, 1e-3, 1e-4, {}, {}};
    HertzMindlin::evaluate(c, s, shear, 1e-8);
    CHECK(norm(shear) == Approx(1e-9).epsilon(1e-12));
    CHECK(dot(shear, s.normal) == Approx(0.0).margin(1e-24));
}

TEST_CASE("Viscous damping opposes the approach", "[contact]") {
    const HertzMindlin::Constants c = sand_pair(0.0, HertzMindlin::restitution_damping(0.5));
    Vec3 shear{};
    const ContactState approach{{0, 0, 1}, 1e-6, 1e-3, 1e-4, {0, 0, -0.1}, {0, 0, -0.1}};
    const ContactState separate{{0, 0, 1}, 1e-6, 1e-3, 1e-4, {0, 0, 0.1}, {0, 0, 0.1}};
    const double elastic = 4.0 / 3.0 * c.e_star * std::sqrt(1e-3) * std::pow(1e-6, 1.5);
    CHECK(HertzMindlin::evaluate(c, approach, shear, 0.0).normal_force > elastic);
    CHECK(HertzMindlin::evaluate(c, separate, shear, 0.0).normal_force < elastic);
    CHECK(HertzMindlin::restitution_damping(1.0) == 0.0);
}

namespace {

// The restitution of a damped Hertz impact, from its equation of motion in
// units of the impact, integrated by RK4 independently of the law's code:
// m delta'' = -(4/3) E* sqrt(R) delta^(3/2) + viscous sqrt(S_n m) delta', with
// S_n = 2 E* sqrt(R delta), becomes x'' = -x^(3/2) - g x^(1/4) x',
// g = -viscous sqrt(3/2), from x = 0 at x' = 1 until x returns to 0.
double hertz_ode_restitution(double viscous, double h) {
    const double g = -viscous * std::sqrt(1.5);
    const auto accel = [g](double x, double u) {
        const double xp = std::max(x, 0.0);
        return -std::pow(xp, 1.5) - g * std::pow(xp, 0.25) * u;
    };
    double x = 0.0, u = 1.0;
    for (int step = 0; step * h < 100.0; ++step) {
        const double k1x = u, k1u = accel(x, u);
        const double k2x = u + 0.5 * h * k1u, k2u = accel(x + 0.5 * h * k1x, k2x);
        const double k3x = u + 0.5 * h * k2u, k3u = accel(x + 0.5 * h * k2x, k3x);
        const double k4x = u + h * k3u, k4u = accel(x + h * k3x, k4x);
        const double x1 = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        const double u1 = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u);
        if (x1 <= 0.0 && step > 0)
            return -(u + x / (x - x1) * (u1 - u));
        x = x1, u = u1;
    }
    return 0.0;
}

} // namespace

TEST_CASE("Hertz damping: the restitution map holds at every e (the contact ODE)", "[contact]") {
    for (double e : {0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 0.99}) {
        const double viscous = HertzMindlin::restitution_damping(e);
        const double fine = hertz_ode_restitution(viscous, 5e-5);
        INFO("e = " << e);
        // The integration has converged (two step sizes agree) ...
        CHECK(hertz_ode_restitution(viscous, 1e-4) == Approx(fine).margin(1e-6));
        // ... and rebounds at the e asked for.
        CHECK(fine == Approx(e).margin(2e-6));
    }
    // Undamped, it rebounds whole.
    CHECK(hertz_ode_restitution(0.0, 5e-5) == Approx(1.0).margin(1e-6));
}

TEST_CASE("Linear spring: force, stiffness, energy and its inverse", "[contact]") {
    LinearSpring::Constants c{2e5, 1e5, 0.5, 0.0};
    Vec3 shear{};
    const ContactState s{{0, 0, 1}, 3e-6, 1e-3, 1e-4, {}, {}};
    const ContactForce f = LinearSpring::evaluate(c, s, shear, 1e-7);
    CHECK(f.force.z == Approx(2e5 * 3e-6).epsilon(1e-14));
    CHECK(LinearSpring::normal_stiffness(c, 1e-3, 3e-6) == 2e5);
    CHECK(LinearSpring::tangential_stiffness(c, 1e-3, 3e-6) == 1e5);
    const double u = LinearSpring::stored_energy(c, 1e-3, 3e-6);
    CHECK(u == Approx(0.5 * 2e5 * 9e-12).epsilon(1e-14));
    CHECK(LinearSpring::overlap_storing(c, 1e-3, u) == Approx(3e-6).epsilon(1e-12));
    // Zero overlap is an idle lane: no force, even moving.
    const ContactState idle{{0, 0, 1}, 0.0, 1e-3, 1e-4, {0, 0, -1}, {0, 0, -1}};
    c.viscous = LinearSpring::restitution_damping(0.5);
    CHECK(norm(LinearSpring::evaluate(c, idle, shear, 1e-7).force) == 0.0);
}

TEST_CASE("Linear spring: tangential spring and Coulomb limit", "[contact]") {
    const LinearSpring::Constants c{2e5, 1e5, 0.3, 0.0};
    Vec3 shear{};
    // Sliding at 1 mm/s for one step of 1e-8 s: well inside the limit.
    const ContactState s{{0, 0, 1}, 3e-6, 1e-3, 1e-4, {1e-3, 0, 0}, {1e-3, 0, 0}};
    const ContactForce stick = LinearSpring::evaluate(c, s, shear, 1e-8);
    CHECK(stick.force.x == Approx(-1e5 * 1e-11).epsilon(1e-12));
    // A spring far past the limit carries mu F_n.
    shear = {1e-3, 0, 0};
    const ContactForce slip = LinearSpring::evaluate(c, s, shear, 1e-8);
    CHECK(-slip.force.x == Approx(0.3 * 2e5 * 3e-6).epsilon(1e-12));
    CHECK(1e5 * shear.x == Approx(0.3 * 2e5 * 3e-6).epsilon(1e-12));
}

TEST_CASE("Both laws' energy and overlap_storing are inverses", "[contact]") {
    const HertzMindlin::Constants h = sand_pair();
    for (double delta : {1e-8, 1e-6, 1e-5}) {
        const double u = HertzMindlin::stored_energy(h, 1e-3, delta);
        CHECK(HertzMindlin::overlap_storing(h, 1e-3, u) == Approx(delta).epsilon(1e-12));
        // The energy is the integral of the force: dU/d(delta) = F_n.
        const double d = delta * 1e-6;
        const double slope = (HertzMindlin::stored_energy(h, 1e-3, delta + d) -
                              HertzMindlin::stored_energy(h, 1e-3, delta - d)) /
                             (2.0 * d);
        Vec3 shear{};
        const ContactState s{{0, 0, 1}, delta, 1e-3, 1e-4, {}, {}};
        CHECK(slope == Approx(HertzMindlin::evaluate(h, s, shear, 0.0).normal_force).epsilon(1e-8));
    }
}

TEST_CASE("The contact stages follow a material reassigned mid-run", "[contact]") {
    // Two grains pressed together and sliding past each other, first of a
    // frictionless material, then given one with friction (as the triaxial
    // protocol restores the grains' friction after isotropic compression).
    // Every grain shares one material throughout, so the stages broadcast
    // one pair's constants: they must be the new pair's.
    auto sim = test::simulation_from(
        "[run]\nduration = 1.0\ndt = 1e-8\n" + test::material("smooth", "none", 0.5, 0.0) +
        test::material("rough", "none", 0.5, 0.5) +
        "[[particle]]\nmaterial = \"smooth\"\nradius = 0.002\nposition = [0.0, 0.0, 0.0]\n"
        "[[particle]]\nmaterial = \"smooth\"\nradius = 0.002\nposition = [0.00399, 0.0, 0.0]\n"
        "velocity = [0.0, 0.1, 0.0]\n");
    const auto index = [&](const std::string& name) {
        for (std::uint32_t m = 0; m < sim->materials().size(); ++m)
            if (sim->materials().material(m).name == name)
                return m;
        FAIL("no material " << name);
        return 0u;
    };
    const auto tangential = [&] { // the force across the line of centres
        const Particles& p = sim->particles();
        const Vec3 d = p.position.get(0) - p.position.get(1);
        const Vec3 n = (1.0 / norm(d)) * d, f = p.force.get(0);
        return norm(f - dot(f, n) * n) / norm(f);
    };
    sim->step();
    CHECK(tangential() < 1e-12);
    sim->reassign_material(index("smooth"), index("rough"));
    sim->step();
    CHECK(tangential() > 1e-6);
}
