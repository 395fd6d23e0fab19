// Instability detection: each check provoked, the message naming what
// happened, and no state that fails a check reaching the caller.

#include "helpers.hpp"

#include <catch2/catch.hpp>

#include <cmath>

using namespace crumble;
using namespace crumble::test;

namespace {

// The benchmarks' dense lattice at n = 4 in its six walls, frictional and
// damped: its critical step is 0.35-0.40 of the Rayleigh time
// (docs/stability.md), set by the tangential springs and spin.
std::string dense(double dt_fraction) {
    const double a = 0.003996, o = 0.002 - 2e-6, l = 3 * a + 2 * o;
    std::string s = "[run]\ndt_fraction = " + num(dt_fraction) +
                    "\nduration = 1.0\nseed = 1\ngravity = [0.0, 0.0, -9.81]\n"
                    "[stability]\nallow_dt_above_rayleigh = true\n" +
                    material("sand", "viscous", 0.5, 0.5) +
                    "[[lattice]]\nmaterial = \"sand\"\nradius = 0.002\norigin = [" + num(o) + ", " +
                    num(o) + ", " + num(o) + "]\nspacing = " + num(a) +
                    "\ncount = [4, 4, 4]\nrandom_speed = 0.01\n";
    const char* names[6] = {"x_lo", "x_hi", "y_lo", "y_hi", "z_lo", "z_hi"};
    const std::string hi = num(l);
    const std::string points[6] = {"[0,0,0]",          "[" + hi + ",0,0]", "[0,0,0]",
                                   "[0," + hi + ",0]", "[0,0,0]",          "[0,0," + hi + "]"};
    const char* normals[6] = {"[1,0,0]", "[-1,0,0]", "[0,1,0]", "[0,-1,0]", "[0,0,1]", "[0,0,-1]"};
    for (int k = 0; k < 6; ++k)
        s += std::string("[[wall]]\nname = \"") + names[k] +
             "\"\nkind = \"plane\"\nmaterial = \"sand\"\npoint = " + points[k] +
             "\nnormal = " + normals[k] + "\n";
    return s;
}

bool finite_state(const Simulation& sim) {
    const Particles& p = sim.particles();
    for (const Vec3Column* c : {&p.position, &p.velocity, &p.force})
        for (std::size_t i = 0; i < p.size(); ++i)
            if (!std::isfinite(c->x[i]) || !std::isfinite(c->y[i]) || !std::isfinite(c->z[i]))
                return false;
    return true;
}

// Steps as a run loop does, checking before each "write" (every 10 steps);
// returns the instability, and checks that every written state was sound.
Instability run_until_unstable(Simulation& sim, std::uint64_t max_steps) {
    double written_energy = sim.energies().total();
    for (std::uint64_t s = 1; s <= max_steps; ++s) {
        try {
            sim.step();
            if (s % 10 == 0) {
                sim.check_stability();
                // What a run writes here passed the checks: finite, in its walls.
                REQUIRE(finite_state(sim));
                REQUIRE(sim.max_overlap_ratio() < 1.0);
                written_energy = sim.energies().total();
            }
        } catch (const InstabilityError& e) {
            INFO("last written energy " << written_energy);
            return e.what_happened;
        }
    }
    FAIL("no instability in " << max_steps << " steps");
    return {};
}

std::string single(const std::string& velocity, const std::string& extra = "") {
    return "[run]\ndt_fraction = 0.2\nduration = 1.0\n" + material("sand") + extra +
           "[[particle]]\nmaterial = \"sand\"\nradius = 0.002\nposition = [0.0, 0.0, 0.00201]\n"
           "velocity = " +
           velocity + "\n";
}

const char* floor_wall = "[[wall]]\nname = \"floor\"\nkind = \"plane\"\nmaterial = \"sand\"\n"
                         "normal = [0.0, 0.0, 1.0]\n";

} // namespace

TEST_CASE("Stability: the dense packing at the default step never trips a check", "[stability]") {
    auto sim = simulation_from(dense(0.2));
    for (int s = 0; s < 3000; ++s)
        sim->step();
    CHECK_NOTHROW(sim->check_stability());
}

TEST_CASE("Stability: twice the critical step is caught by the energy check", "[stability]") {
    auto sim = simulation_from(dense(0.8));
    const Instability i = run_until_unstable(*sim, 2000);
    CHECK(i.kind == InstabilityKind::energy);
    CHECK(i.step <= 200);
    CHECK(i.value > i.limit);
    CHECK_THAT(i.message, Catch::StartsWith("unstable at step " + std::to_string(i.step)));
    CHECK_THAT(i.message, Catch::Contains("the energy grew without work input"));
    CHECK_THAT(i.message, Catch::Contains("the fastest particle is"));
}

TEST_CASE("Stability: five times the critical step is caught within a few steps", "[stability]") {
    auto sim = simulation_from(dense(2.0));
    const Instability i = run_until_unstable(*sim, 2000);
    // The lattice bursts through its walls before anything overflows.
    CHECK((i.kind == InstabilityKind::through_wall || i.kind == InstabilityKind::overlap ||
           i.kind == InstabilityKind::energy));
    CHECK(i.step <= 20);
    CHECK(i.particle < 64);
}

TEST_CASE("Stability: a NaN velocity is named with its particle", "[stability]") {
    auto sim = simulation_from(dense(0.2));
    SimulationState s = sim->state();
    s.step.particles.velocity.y[17] = NAN;
    // Named by its id: the storage is in Morton order, not in id order.
    const std::uint64_t id = s.step.particles.id[17];
    sim->restore(std::move(s));
    try {
        sim->check_stability();
        FAIL("no instability");
    } catch (const InstabilityError& e) {
        CHECK(e.what_happened.kind == InstabilityKind::not_finite);
        CHECK(e.what_happened.particle == id);
        CHECK_THAT(std::string(e.what()), Catch::Contains("particle " + std::to_string(id) +
                                                          " has a non-finite velocity (nan)"));
    }
}

TEST_CASE("Stability: an overlap above stability.max_overlap stops the run", "[stability]") {
    // A Hertz impact at 100 m/s overlaps about 9 % of the radius.
    auto sim = simulation_from(
        single("[0.0, 0.0, -100.0]", "[stability]\nmax_overlap = 0.05\ncheck_every = 1\n") +
        floor_wall);
    const Instability i = run_until_unstable(*sim, 1000);
    CHECK(i.kind == InstabilityKind::overlap);
    CHECK(i.value > 0.05);
    CHECK_THAT(i.message, Catch::Contains("particle 0 overlaps wall 'floor' by"));
    CHECK_THAT(i.message, Catch::Contains("(stability.max_overlap = 5 %)"));
}

TEST_CASE("Stability: a particle shot through a wall is caught before the next rebuild",
          "[stability]") {
    // 10 km/s: four diameters per step, through the floor in one.
    auto sim = simulation_from(single("[0.0, 0.0, -1e4]") + floor_wall);
    try {
        sim->step();
        sim->step();
        FAIL("no instability");
    } catch (const InstabilityError& e) {
        CHECK(e.what_happened.kind == InstabilityKind::through_wall);
        CHECK(e.what_happened.step <= 2);
        CHECK_THAT(std::string(e.what()),
                   Catch::Contains("particle 0 passed through wall 'floor'"));
    }
}

TEST_CASE("Stability: a particle through a cylinder's mantle is caught", "[stability]") {
    auto sim = simulation_from(
        "[run]\nduration = 1.0\n" + material("sand") +
        "[[particle]]\nmaterial = \"sand\"\nradius = 0.002\nposition = [0.0, 0.0, 0.01]\n"
        "velocity = [1e4, 0.0, 0.0]\n[[wall]]\nname = \"cell\"\nkind = \"cylinder\"\n"
        "material = \"sand\"\nradius = 0.01\nheight = 0.02\n");
    const Instability i = run_until_unstable(*sim, 10);
    CHECK(i.kind == InstabilityKind::through_wall);
    CHECK_THAT(i.message, Catch::Contains("passed through wall 'cell'"));
}

TEST_CASE("Stability: leaving the domain box stops the run", "[stability]") {
    auto sim = simulation_from(
        single("[0.0, 0.0, 10.0]",
               "[stability]\ndomain_min = [-0.1, -0.1, -0.1]\ndomain_max = [0.1, 0.1, 0.1]\n"));
    const Instability i = run_until_unstable(*sim, 100000);
    CHECK(i.kind == InstabilityKind::left_domain);
    CHECK(i.value > 0.1);
    CHECK(i.limit == 0.1);
    CHECK_THAT(i.message, Catch::Contains("particle 0 left the domain: z = "));
    // Free flight at 10 m/s: out between the last two checks before 0.1 m.
    CHECK(i.time * 10.0 > 0.098 - 0.002);
}

TEST_CASE("Stability: the default domain holds what the scene puts at the start", "[stability]") {
    auto sim = simulation_from(dense(0.2));
    const DomainBox& d = sim->stability().domain();
    // The lattice is 16 mm wide: the box reaches its extent plus ten
    // diameters beyond it on every side.
    CHECK(d.lo.x == Approx(-(0.016 + 0.04)).epsilon(0.01));
    CHECK(d.hi.z == Approx(0.016 + 0.016 + 0.04).epsilon(0.01));
}

TEST_CASE("Stability: a time step above the Rayleigh time is refused unless allowed",
          "[stability]") {
    const std::string scene = "[run]\ndt_fraction = 2.0\nduration = 1.0\n" + material("sand") +
                              "[[particle]]\nmaterial = \"sand\"\nradius = 0.002\n"
                              "position = [0.0, 0.0, 0.0]\n";
    CHECK_THROWS_WITH(parse_scene(scene, "t.toml", "."),
                      Catch::Contains("run.dt_fraction: must lie in (0, 1]"));
    CHECK_THROWS_WITH(simulation_from(scene, {"run.dt_fraction=0.5", "run.dt=1e-5"}),
                      Catch::Contains("is unstable: it exceeds the Rayleigh time"));
    CHECK_NOTHROW(simulation_from(scene, {"stability.allow_dt_above_rayleigh=true"}));
}
