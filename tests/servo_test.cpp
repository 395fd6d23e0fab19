// Servo walls and the stress-controlled oedometer protocol.

#include "engine/oedometer.hpp"
#include "helpers.hpp"

#include <catch2/catch.hpp>

using namespace crumble;
using namespace crumble::test;

namespace {

// 64 grains of 4 mm in a 16 mm box, a servo lid 1 mm above them.
std::string boxed_block(double stress, const std::string& extra = "") {
    std::string s = "[run]\nduration = 1.0\n" + material("sand", "local", 0.5, 0.5) +
                    "[[lattice]]\nmaterial = \"sand\"\nradius = 0.002\norigin = [0.002, 0.002, 0.002]\n"
                    "spacing = 0.004\ncount = [4, 4, 4]\n";
    const char* walls[5][3] = {{"base", "[0,0,0]", "[0,0,1]"},     {"x0", "[0,0,0]", "[1,0,0]"},
                               {"x1", "[0.016,0,0]", "[-1,0,0]"}, {"y0", "[0,0,0]", "[0,1,0]"},
                               {"y1", "[0,0.016,0]", "[0,-1,0]"}};
    for (auto& w : walls)
        s += std::string("[[wall]]\nname = \"") + w[0] + "\"\nkind = \"plane\"\nmaterial = \"sand\"\npoint = " +
             w[1] + "\nnormal = " + w[2] + "\n";
    s += "[[wall]]\nname = \"lid\"\nkind = \"plane\"\nmaterial = \"sand\"\npoint = [0, 0, 0.017]\n"
         "normal = [0, 0, -1]\nservo_stress = " + num(stress) + "\nservo_area = 0.000256\n"
         "servo_max_speed = 0.1\n";
    return s + extra;
}

} // namespace

TEST_CASE("A servo wall reaches and holds its target stress within 1 %", "[servo]") {
    for (double stress : {2e5, 2e6}) {
        auto sim = simulation_from(boxed_block(stress));
        const std::size_t lid = sim->wall_index("lid");
        const double target = stress * 0.000256;
        for (int s = 0; s < 30000; ++s)
            sim->step();
        double worst = 0.0;
        for (int s = 0; s < 3000; ++s) {
            sim->step();
            const double load = sim->wall_force(lid).z; // the lid is pushed up
            worst = std::max(worst, std::abs(load - target) / target);
        }
        INFO("target " << stress << " Pa: worst load error over 3,000 steps " << worst);
        CHECK(worst < 0.01);
        // Bounded speed: never faster than the set maximum.
        CHECK(norm(sim->walls()[lid].velocity) <= 0.1 + 1e-12);
    }
}

TEST_CASE("The oedometer takes a packing through its stresses, denser at each", "[servo][oedometer]") {
    const Scene scene = parse_scene(
        boxed_block(1e5, "[oedometer]\nplaten = \"lid\"\nbase = \"base\"\narea = 0.000256\n"
                         "stresses = [1e5, 1e6, 4e6]\nsettle_steps = 500\n"),
        "oed.toml", ".");
    REQUIRE(scene.oedometer);
    Simulation sim(scene.world);
    std::vector<OedometerStage> stages;
    run_oedometer(sim, *scene.oedometer, [&](const OedometerStage& s) { stages.push_back(s); }, [] {});
    REQUIRE(stages.size() == 3);
    for (std::size_t k = 0; k < stages.size(); ++k) {
        CHECK(stages[k].settled);
        CHECK(stages[k].stress == Approx(stages[k].target_stress).epsilon(0.01));
        if (k > 0)
            CHECK(stages[k].void_ratio < stages[k - 1].void_ratio);
    }
    // Simple cubic packing: e = 6/pi - 1 = 0.91 less the elastic squeeze.
    CHECK(stages[0].void_ratio == Approx(6.0 / std::numbers::pi - 1.0).epsilon(0.01));
}
