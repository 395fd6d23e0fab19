// Where single precision fails (docs/architecture.md, "Precision"): a
// fragment 400 times smaller than a 4 mm grain, at the specimen's 0.1 m
// coordinates, loaded as the 4 MPa test loads it, overlaps its neighbour by
// about 3e-8 m: four float steps of a coordinate there. The engine's path,
// double positions into the contact evaluator, must give Hertz's force; the
// same arithmetic on float positions is shown to miss it by tens of percent
// (float arithmetic after double differences does not), and a float
// coordinate cannot take the fragment's per-step displacement at all.

#include "helpers.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

using namespace crumble;
using namespace crumble::test;

namespace {

constexpr double fragment_radius = 0.004 / 400.0 / 2.0; // 5 micrometres
constexpr double confining = 4e6;                       // Pa, the paper's highest sigma_3

// The Hertz overlap of two fragments carrying the force sigma d^2.
double loaded_overlap() {
    const double d = 2.0 * fragment_radius;
    const double force = confining * d * d;
    const double r_eff = 0.5 * fragment_radius;
    return std::pow(3.0 * force / (4.0 * sand_e_star() * std::sqrt(r_eff)), 2.0 / 3.0);
}

struct Placement {
    Vec3 a, b; // centres
};

// Pairs along a skew direction at coordinates from 0.0625 to 0.1 m, where a
// float steps by 7.5e-9 m.
Placement placement(int k, double overlap) {
    const double x0 = 0.0625 + 0.0375 * k / 127.0;
    const Vec3 a{x0, 0.1 - 0.3 * (x0 - 0.0625), 0.075 + 0.2 * (x0 - 0.0625)};
    const Vec3 dir = (1.0 / std::sqrt(14.0)) * Vec3{1.0, 2.0, 3.0};
    return {a, a + (2.0 * fragment_radius - overlap) * dir};
}

std::string particle(Vec3 c, Vec3 v = {}) {
    return "[[particle]]\nmaterial = \"sand\"\nradius = " + num(fragment_radius) +
           "\nposition = [" + num(c.x) + ", " + num(c.y) + ", " + num(c.z) + "]\nvelocity = [" +
           num(v.x) + ", " + num(v.y) + ", " + num(v.z) + "]\n";
}

double hertz_force(double overlap) {
    return 4.0 / 3.0 * sand_e_star() * std::sqrt(0.5 * fragment_radius) * std::pow(overlap, 1.5);
}

} // namespace

TEST_CASE("Fragment overlaps at the specimen's coordinates come from double positions",
          "[precision]") {
    const double overlap = loaded_overlap();
    REQUIRE(overlap > 2e-8);
    REQUIRE(overlap < 4e-8);
    double worst_engine = 0.0, worst_float = 0.0, worst_mixed = 0.0;
    for (int k = 0; k < 128; ++k) {
        const Placement pl = placement(k, overlap);
        auto sim = simulation_from("[run]\nsteps = 1\n" + material("sand") + particle(pl.a) +
                                   particle(pl.b));
        REQUIRE(sim->pair_contacts().size() == 1);
        // The engine's overlap and the evaluator's force from it.
        const double engine_overlap = sim->pair_contacts().overlap(0);
        const double engine_force = norm(sim->pair_contacts().force(0));
        worst_engine = std::max({worst_engine, std::abs(engine_overlap / overlap - 1.0),
                                 std::abs(engine_force / hertz_force(overlap) - 1.0)});

        // All float: the same geometry from float positions, then the same evaluator.
        const auto f = [](double v) { return static_cast<float>(v); };
        const float dx = f(pl.a.x) - f(pl.b.x), dy = f(pl.a.y) - f(pl.b.y),
                    dz = f(pl.a.z) - f(pl.b.z);
        const float float_overlap =
            2.0f * f(fragment_radius) - std::sqrt(dx * dx + dy * dy + dz * dz);
        const ContactState s{{1.0, 0.0, 0.0},
                             std::max(0.0, static_cast<double>(float_overlap)),
                             0.5 * fragment_radius,
                             1.0,
                             {},
                             {}};
        Vec3 shear;
        const double float_force = norm(
            HertzMindlin::evaluate(sim->materials().pair<HertzMindlin>(0, 0), s, shear, 0.0).force);
        worst_float = std::max(worst_float, std::abs(float_force / hertz_force(overlap) - 1.0));

        // The mix a float kernel may take: differences of double positions,
        // then float arithmetic.
        const float mx = f(pl.a.x - pl.b.x), my = f(pl.a.y - pl.b.y), mz = f(pl.a.z - pl.b.z);
        const float mixed_overlap =
            2.0f * f(fragment_radius) - std::sqrt(mx * mx + my * my + mz * mz);
        worst_mixed = std::max(worst_mixed, std::abs(mixed_overlap / overlap - 1.0));
    }
    INFO("overlap " << overlap << " m; worst relative error: engine " << worst_engine
                    << ", float positions " << worst_float << ", float after double differences "
                    << worst_mixed);
    // 1e-3 admits float arithmetic on differences of double positions (a
    // SIMD kernel's choice) and refuses float positions, whose worst case
    // is tens of percent.
    CHECK(worst_engine < 1e-3);
    CHECK(worst_mixed < 1e-3);
    CHECK(worst_float > 0.2);
}

TEST_CASE("A slow fragment at the specimen's coordinates moves by its v dt every step",
          "[precision]") {
    // Creeping at 1 mm/s with its own automatic step (0.2 of its Rayleigh time,
    // about 1e-9 s), a fragment moves 1e-12 m a step: 1/7000 of a float step at 0.1 m.
    const Vec3 start{0.1, 0.1, 0.1}, v{1e-3, 0.0, 0.0};
    auto sim = simulation_from("[run]\nsteps = 1\n" + material("sand") + particle(start, v));
    const double step = v.x * sim->dt();
    REQUIRE(step < 2e-12);
    for (int s = 0; s < 1000; ++s)
        sim->step();
    const double moved = sim->particles().position.x[0] - start.x;
    CHECK(moved == Approx(1000 * step).epsilon(1e-3));

    float x = static_cast<float>(start.x);
    for (int s = 0; s < 1000; ++s)
        x += static_cast<float>(step);
    CHECK(x == static_cast<float>(start.x)); // a float coordinate never moves
}
