// The Hertz–Mindlin evaluator on its own: force values, stiffness, slip.

#include "kernels/hertz_mindlin.hpp"

#include <catch2/catch.hpp>

using namespace crumble;

namespace {

ContactConstants sand_pair(double friction = 0.5, double viscous = 0.0) {
    const double e = 70e9, nu = 0.25;
    ContactConstants c;
    c.e_star = 1.0 / (2.0 * (1.0 - nu * nu) / e);
    c.g_star = 1.0 / (2.0 * 2.0 * (2.0 - nu) * (1.0 + nu) / e);
    c.friction = friction;
    c.viscous = viscous;
    return c;
}

} // namespace

TEST_CASE("Hertz normal force is (4/3) E* sqrt(R*) delta^(3/2)", "[contact]") {
    const ContactConstants c = sand_pair();
    for (double delta : {1e-9, 1e-7, 4e-6, 1e-5}) {
        Vec3 shear{};
        const ContactState s{{0, 0, 1}, delta, 1e-3, 1e-4, {}, {}};
        const ContactForce f = hertz_mindlin(c, s, shear, 1e-7);
        const double expected = 4.0 / 3.0 * c.e_star * std::sqrt(1e-3) * std::pow(delta, 1.5);
        CHECK(f.force.z == Approx(expected).epsilon(1e-12));
        CHECK(f.force.x == 0.0);
        CHECK(f.normal_force == Approx(expected).epsilon(1e-12));
    }
}

TEST_CASE("Mindlin spring: stiffness 8 G* sqrt(R* delta) below the Coulomb limit", "[contact]") {
    const ContactConstants c = sand_pair(0.5);
    const double delta = 4e-6, r = 1e-3, dt = 1e-8;
    Vec3 shear{};
    const ContactState s{{0, 0, 1}, delta, r, 1e-4, {1e-3, 0, 0}, {1e-3, 0, 0}};
    const ContactForce f = hertz_mindlin(c, s, shear, dt);
    CHECK(shear.x == Approx(1e-11));
    CHECK(f.force.x == Approx(-8.0 * c.g_star * std::sqrt(r * delta) * 1e-11).epsilon(1e-12));
}

TEST_CASE("Coulomb limit truncates the spring while sliding", "[contact]") {
    const ContactConstants c = sand_pair(0.3);
    const double delta = 4e-6, r = 1e-3;
    Vec3 shear{1e-3, 0, 0}; // far beyond the elastic range
    const ContactState s{{0, 0, 1}, delta, r, 1e-4, {0.5, 0, 0}, {0.5, 0, 0}};
    const ContactForce f = hertz_mindlin(c, s, shear, 1e-8);
    const double fn = f.normal_force;
    CHECK(std::hypot(f.force.x, f.force.y) == Approx(0.3 * fn).epsilon(1e-12));
    CHECK(f.force.x < 0.0);
    // The truncated spring holds exactly the limit force.
    CHECK(8.0 * c.g_star * std::sqrt(r * delta) * shear.x == Approx(0.3 * fn).epsilon(1e-12));
}

TEST_CASE("The spring turns with the contact plane and keeps its length", "[contact]") {
    const ContactConstants c = sand_pair(0.5);
    Vec3 shear{1e-9, 0, 0};
    const double a = 0.1; // the normal tilts by 0.1 rad about y
    const ContactState s{{std::sin(a), 0, std::cos(a)}, 4e-6, 1e-3, 1e-4, {}, {}};
    hertz_mindlin(c, s, shear, 1e-8);
    CHECK(norm(shear) == Approx(1e-9).epsilon(1e-12));
    CHECK(dot(shear, s.normal) == Approx(0.0).margin(1e-24));
}

TEST_CASE("Viscous damping opposes the approach", "[contact]") {
    const ContactConstants c = sand_pair(0.0, viscous_factor(0.5));
    Vec3 shear{};
    const ContactState approach{{0, 0, 1}, 1e-6, 1e-3, 1e-4, {0, 0, -0.1}, {0, 0, -0.1}};
    const ContactState separate{{0, 0, 1}, 1e-6, 1e-3, 1e-4, {0, 0, 0.1}, {0, 0, 0.1}};
    const double elastic = 4.0 / 3.0 * c.e_star * std::sqrt(1e-3) * std::pow(1e-6, 1.5);
    CHECK(hertz_mindlin(c, approach, shear, 0.0).normal_force > elastic);
    CHECK(hertz_mindlin(c, separate, shear, 0.0).normal_force < elastic);
    CHECK(viscous_factor(1.0) == 0.0);
}
