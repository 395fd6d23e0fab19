// The triaxial protocol on a small specimen, in the rigid servo cell and in
// the membrane: the series obeys its own definitions, a dense unbreakable
// specimen dilates after its peak, and weak grains break and contract it.

#include "engine/protocols/triaxial.hpp"
#include "helpers.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>

using namespace crumble;
using namespace crumble::test;

namespace {

struct Run {
    std::vector<TriaxialRow> rows;
    std::map<std::string, std::string> stages;
    std::uint64_t shear_steps = 0;
    // The fewest steps between two checks that broke grains (in shear), seen
    // as the breakage count's jumps.
    std::uint64_t fewest_between_rounds = UINT64_MAX;
};

// The grains' largest friction while the protocol compresses them, and in shear.
struct Frictions {
    double compression = -1.0, shear = -1.0;
};

double largest_friction(const Simulation& sim) {
    double mu = 0.0;
    for (std::uint32_t m : sim.particles().material)
        mu = std::max(mu, sim.materials().material(m).friction);
    return mu;
}

Run triaxial(const std::string& breakage, const std::string& boundary,
             const std::string& extra = "", Frictions* frictions = nullptr,
             double axial_strain_max = 0.05) {
    const std::string scene =
        "[run]\nseed = 1\n" + material("sand", "local", 0.5, 0.5) + breakage +
        "[triaxial]\ngrains = 400\ngrain_diameter = 0.004\nheight = 0.049254\n"
        "diameter = 0.024627\nvoid_ratio = 0.75\nconfining_pressure = 1e6\n"
        "axial_strain_max = " +
        num(axial_strain_max) +
        "\nincrement_steps = 100\nexpansion_steps = 20000\n"
        "settle_steps = 300\nboundary = \"" +
        boundary + "\"\n" + extra;
    const Scene s = parse_scene(scene, "triaxial.toml", ".");
    REQUIRE(s.triaxial);
    Run run;
    TriaxialCallbacks cb;
    cb.on_stage = [&](const std::string& stage, const std::string& report) {
        run.stages[stage] = report;
    };
    cb.on_row = [&](const TriaxialRow& row, Simulation&) { run.rows.push_back(row); };
    bool shearing = false;
    std::size_t breakages = 0;
    std::uint64_t last_round = 0;
    cb.on_step = [&](const Simulation& sim) {
        if (frictions && !shearing)
            frictions->compression = std::max(frictions->compression, largest_friction(sim));
        if (!shearing)
            return;
        ++run.shear_steps;
        if (sim.breakages() != breakages) {
            if (last_round > 0)
                run.fewest_between_rounds =
                    std::min(run.fewest_between_rounds, run.shear_steps - last_round);
            breakages = sim.breakages();
            last_round = run.shear_steps;
        }
    };
    cb.on_shear_start = [&](const Simulation& sim) {
        shearing = true;
        breakages = sim.breakages();
        if (frictions)
            frictions->shear = largest_friction(sim);
    };
    run_triaxial(s.world, *s.triaxial, cb);
    return run;
}

} // namespace

TEST_CASE(
    "Triaxial: the series obeys its definitions, dense grains dilate, weak ones break and contract",
    "[triaxial]") {
    const std::string boundary = GENERATE(as<std::string>{}, "rigid", "membrane");
    INFO("boundary " << boundary);
    const Run strong = triaxial("", boundary);
    const Run weak = triaxial("[breakage]\nq0 = 5e6\nrelax_steps = 300\n", boundary);

    for (const Run* run : {&strong, &weak}) {
        REQUIRE(run->rows.size() == 500);
        CHECK_THAT(run->stages.at("isotropic"), Catch::Contains("reached sigma3"));
        CHECK_THAT(run->stages.at("sample"), Catch::Contains("void ratio 0.75"));
        const double solid = run->rows.front().volume / (1.0 + run->rows.front().void_ratio);
        for (const TriaxialRow& r : run->rows) {
            CHECK(r.deviatoric_stress == Approx(r.axial_stress - 1e6).margin(1e-6));
            CHECK(r.mean_stress == Approx((r.axial_stress + 2e6) / 3.0).epsilon(1e-12));
            CHECK(r.stress_ratio == Approx(r.deviatoric_stress / r.mean_stress).epsilon(1e-12));
            CHECK(r.volume / (1.0 + r.void_ratio) ==
                  Approx(solid).epsilon(1e-9)); // volume of solids kept
            // The cell's servo holds sigma3, lagging the platen's moves: rows are
            // taken right after a move; the worst seen is 3.9 % (Release) and
            // 12.2 % (the sanitizer build in Morton order, whose rounding gives
            // another history). The membrane applies it as a pressure; what its
            // contacts pass to the grains away from the rims, on a specimen only
            // 15 rings high, is within 5.9 % in the runs seen.
            CHECK(r.radial_stress == Approx(1e6).epsilon(boundary == "rigid" ? 0.15 : 0.10));
        }
        CHECK(run->rows.back().axial_strain == Approx(0.05).epsilon(1e-9));
        // Dilatancy reads back over 0.5 % of axial strain, 50 rows of 1e-4:
        // undefined (NaN, an empty cell) before, a number after.
        for (std::size_t k = 0; k < run->rows.size(); ++k) {
            INFO("row " << k);
            CHECK(std::isnan(run->rows[k].dilatancy) == (k < 50));
        }
    }

    // Dense and unbreakable: past its peak, it dilates (contraction positive).
    const auto peak =
        std::max_element(strong.rows.begin(), strong.rows.end(), [](auto& a, auto& b) {
            return a.deviatoric_stress < b.deviatoric_stress;
        });
    INFO("unbreakable: peak q " << peak->deviatoric_stress << " Pa at " << peak->axial_strain
                                << ", final volumetric strain "
                                << strong.rows.back().volumetric_strain);
    CHECK(strong.rows.back().volumetric_strain < peak->volumetric_strain);
    CHECK(strong.rows.back().volumetric_strain < 0.0);
    CHECK(strong.rows.back().breakages == 0);

    // Weak grains: breakage, and more contraction than the unbreakable specimen.
    INFO("weak grains: final volumetric strain " << weak.rows.back().volumetric_strain << ", "
                                                 << weak.rows.back().breakages << " breakages");
    CHECK(weak.rows.back().breakages > 10);
    CHECK(weak.rows.back().volumetric_strain > strong.rows.back().volumetric_strain + 0.01);

    // Paced in time: fragments shorten the step, and each move takes more
    // steps for the same duration. I = (travel / duration / h) d sqrt(rho / p'),
    // so I h sqrt(p') is the inverse duration, which stays within the
    // rounding of the step count up to an even number (2 in 100).
    REQUIRE(weak.rows.back().dt < 0.9 * weak.rows.front().dt);
    const auto inverse_duration = [](const TriaxialRow& r) {
        return r.inertial_number * r.height * std::sqrt(r.mean_stress);
    };
    for (const TriaxialRow& r : weak.rows) {
        INFO("at axial strain " << r.axial_strain << ", dt " << r.dt);
        CHECK(inverse_duration(r) == Approx(inverse_duration(weak.rows.front())).epsilon(0.02));
    }
}

TEST_CASE("Triaxial: relaxations that end when the grains are quiet shear as far in fewer steps, "
          "none shorter than its least",
          "[triaxial][relax]") {
    const std::string weak = "[breakage]\nq0 = 5e6\nrelax_steps = 300\n";
    const Run fixed = triaxial(weak, "membrane", "", nullptr, 0.02);
    const Run quiet = triaxial(weak + "relax_end = \"quiet\"\nrelax_min_steps = 60\n", "membrane",
                               "", nullptr, 0.02);
    for (const Run* run : {&fixed, &quiet}) {
        REQUIRE(run->rows.size() == 200);
        CHECK(run->rows.back().axial_strain == Approx(0.02).epsilon(1e-9));
        CHECK(run->rows.back().breakages > run->rows.front().breakages);
    }
    INFO("shear steps: " << fixed.shear_steps << " fixed, " << quiet.shear_steps << " quiet");
    CHECK(quiet.shear_steps < fixed.shear_steps);
    CHECK(fixed.fewest_between_rounds >= 300);
    CHECK(quiet.fewest_between_rounds >= 60);
}

TEST_CASE("A frictionless isotropic compression packs the specimen denser, and shear has the "
          "grains' friction again",
          "[triaxial]") {
    Frictions dense, plain;
    const Run smooth = triaxial("", "membrane", "compression_friction = 0.0\n", &dense, 0.001);
    const Run rough = triaxial("", "membrane", "", &plain, 0.001);
    CHECK(dense.compression == 0.0);
    CHECK(dense.shear == 0.5);
    CHECK(plain.compression == 0.5);
    CHECK(plain.shear == 0.5);
    CHECK_THAT(smooth.stages.at("isotropic"),
               Catch::Contains("grain friction 0 (restored to 0.5 for shear)"));
    const double e_smooth = smooth.rows.front().void_ratio, e_rough = rough.rows.front().void_ratio;
    INFO("void ratio at the start of shear: " << e_smooth << " compressed without friction, "
                                              << e_rough << " with it");
    CHECK(e_smooth < e_rough - 0.015);
}

TEST_CASE("Triaxial definitions that cannot run are refused", "[triaxial][scene]") {
    CHECK_THROWS_WITH(
        parse_scene("[run]\n" + material("sand") + "[triaxial]\ncompression_friction = -0.1\n",
                    "t.toml", "."),
        Catch::Contains("triaxial.compression_friction") &&
            Catch::Contains("must not be negative"));
    CHECK_THROWS_WITH(
        parse_scene("[run]\n" + material("sand") + "[triaxial]\nsettle_void_ratio = 0\n", "t.toml",
                    "."),
        Catch::Contains("triaxial.settle_void_ratio") && Catch::Contains("must be positive"));
    const std::string base = "[run]\n" + material("sand");
    CHECK_THROWS_WITH(parse_scene(base + "[triaxial]\nboundary = \"paper\"\n", "t.toml", "."),
                      Catch::Contains("triaxial.boundary"));
    CHECK_THROWS_WITH(parse_scene(base + "[triaxial]\npacing = \"real\"\n", "t.toml", "."),
                      Catch::Contains("triaxial.pacing") &&
                          Catch::Contains("\"time\" or \"steps\""));
    CHECK_THROWS_WITH(parse_scene(base + "[triaxial]\nincrement_steps = 99\n", "t.toml", "."),
                      Catch::Contains("triaxial.increment_steps") && Catch::Contains("even"));
    const Scene wrong = parse_scene(base + "[triaxial]\ngrains = 1000\n", "t.toml", ".");
    CHECK_THROWS_WITH(check_triaxial(wrong.world, *wrong.triaxial),
                      Catch::Contains("not grain_diameter = 0.004"));
    const Scene extra =
        parse_scene(base + "[triaxial]\n[[particle]]\nmaterial = \"sand\"\nradius = 0.001\n"
                           "position = [0, 0, 0]\n",
                    "t.toml", ".");
    CHECK_THROWS_WITH(check_triaxial(extra.world, *extra.triaxial),
                      Catch::Contains("makes the specimen"));
}
