// The stable/unstable boundary against the time step, as a fraction of the
// Rayleigh time, for docs/stability.md: a dense packing (frictional and
// frictionless) and a sheared specimen (the quick triaxial test, briefly).
// Each run goes until the stability checks stop it or it ends; the chart
// shows the fraction of the run completed.
//
//   stability_chart SOURCE_DIR OUTPUT_DIR [--png]
//
// writes OUTPUT_DIR/boundary.csv, stability.svg (and stability.png);
//
//   stability_chart --overhead SCENE
//
// prints what the checks cost on SCENE.

#include "engine/protocols/triaxial.hpp"
#include "io/checkpoint.hpp"
#include "io/scene.hpp"
#include "io/svg_chart.hpp"

#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

using namespace crumble;

namespace {

struct Outcome {
    double completed = 1.0; // fraction of the run done before a check stopped it
    std::string what = "completed";
};

std::string fraction_text(double f) {
    char s[32];
    std::snprintf(s, sizeof s, "%.3g", f);
    return s;
}

Outcome dense(const std::filesystem::path& src, double f, const std::string& friction) {
    const Scene scene =
        load_scene(src / "scenes/stability-dense.toml",
                   {"run.dt_fraction=" + fraction_text(f), "material.sand.friction=" + friction});
    Simulation sim(scene.world);
    const std::uint64_t total = *scene.steps;
    try {
        for (std::uint64_t s = 0; s < total; ++s)
            sim.step();
        sim.check_stability();
    } catch (const InstabilityError& e) {
        return {static_cast<double>(e.what_happened.step) / static_cast<double>(total),
                to_string(e.what_happened.kind)};
    }
    return {};
}

Outcome sheared(const std::filesystem::path& src, double f) {
    const Scene scene =
        load_scene(src / "scenes/triaxial-quick.toml",
                   {"run.dt_fraction=" + fraction_text(f), "stability.allow_dt_above_rayleigh=true",
                    "triaxial.axial_strain_max=0.01"});
    const TriaxialDef& def = *scene.triaxial;
    const double increments = def.axial_strain_max / def.strain_increment;
    double rows = 0.0;
    std::string stage = "radius expansion";
    TriaxialCallbacks cb;
    cb.on_stage = [&](const std::string& done, const std::string&) {
        stage = done == "sample" ? "isotropic compression" : "shear";
    };
    cb.on_row = [&](const TriaxialRow&, Simulation& sim) {
        sim.check_stability();
        rows += 1.0;
    };
    cb.on_step = [](const Simulation&) {};
    try {
        run_triaxial(scene.world, def, cb);
    } catch (const InstabilityError& e) {
        return {rows / increments, std::string(to_string(e.what_happened.kind)) + " during " +
                                       stage + " (step " + std::to_string(e.what_happened.step) +
                                       ")"};
    }
    return {};
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The cost of the checks on a scene: one step with the work accounting on
// and off, one full check; the least of five rounds (other processes only
// ever add time).
int overhead(const std::filesystem::path& scene_file) {
    const auto per_step = [&](const std::vector<std::string>& set) {
        const Scene scene = load_scene(scene_file, set);
        Simulation sim(scene.world);
        for (int s = 0; s < 200; ++s)
            sim.step();
        double best = INFINITY, best_check = INFINITY;
        for (int round = 0; round < 5; ++round) {
            auto t0 = std::chrono::steady_clock::now();
            for (int s = 0; s < 200; ++s)
                sim.step();
            best = std::min(best, seconds_since(t0) / 200);
            t0 = std::chrono::steady_clock::now();
            for (int s = 0; s < 20; ++s)
                sim.check_stability();
            best_check = std::min(best_check, seconds_since(t0) / 20);
        }
        return std::pair{best, best_check};
    };
    const auto [plain, unchecked] =
        per_step({"stability.check_every=0", "stability.energy_tolerance=0"});
    const auto [step, check] = per_step({"stability.check_every=0"});
    std::printf("%s: step %.4g ms without the checks, %.4g ms with the boundary work "
                "accounting (%+.2g %%); one full check %.4g ms = %.3g steps, %.3g %% of a run "
                "at check_every = 100\n",
                scene_file.string().c_str(), plain * 1e3, step * 1e3, (step / plain - 1) * 100,
                check * 1e3, check / plain, check / plain);
    // A checkpoint of the state after the warm-up: its size and the time to
    // gather, write, fsync and rename it.
    const Scene scene = load_scene(scene_file, {});
    Simulation sim(scene.world);
    for (int s = 0; s < 200; ++s)
        sim.step();
    const std::filesystem::path file =
        std::filesystem::temp_directory_path() / "crumble-overhead-checkpoint.bin";
    double best = INFINITY;
    for (int round = 0; round < 3; ++round) {
        const auto t0 = std::chrono::steady_clock::now();
        Checkpoint c;
        c.state = sim.state();
        write_checkpoint(file, c);
        best = std::min(best, seconds_since(t0));
    }
    std::printf(
        "  checkpoint: %.4g MB (%.0f bytes per particle), written in %.3g ms = %.3g steps\n",
        static_cast<double>(std::filesystem::file_size(file)) / 1e6,
        static_cast<double>(std::filesystem::file_size(file)) /
            static_cast<double>(sim.particles().size()),
        best * 1e3, best / plain);
    std::filesystem::remove(file);
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    if (argc == 3 && std::string(argv[1]) == "--overhead") {
        tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
        return overhead(argv[2]);
    }
    if (argc < 3) {
        std::fprintf(stderr, "usage: stability_chart SOURCE_DIR OUTPUT_DIR [--png]\n");
        return 2;
    }
    const std::filesystem::path src = argv[1], out = argv[2];
    const bool png = argc > 3 && std::string(argv[3]) == "--png";
    tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
    std::filesystem::create_directories(out);

    const std::vector<double> fractions = {0.1, 0.2, 0.25, 0.3, 0.35, 0.375, 0.4, 0.5, 0.6,
                                           0.7, 0.8, 1.0,  1.2, 1.3,  1.4,   1.6, 1.8, 2.0};
    ChartSeries frictional{"dense packing, friction 0.5", {}, {}};
    ChartSeries smooth{"dense packing, frictionless", {}, {}};
    ChartSeries shear{"triaxial-quick, sheared to 1 %", {}, {}};
    std::ofstream csv(out / "boundary.csv");
    csv << "case,dt_fraction,completed,stopped_by\n";
    const auto add = [&](ChartSeries& series, const char* name, double f, const Outcome& o) {
        series.x.push_back(f);
        series.y.push_back(o.completed);
        csv << name << "," << f << "," << o.completed << "," << o.what << "\n";
        std::cerr << name << " " << f << ": " << o.completed << " " << o.what << "\n";
    };
    for (double f : fractions) {
        add(frictional, "dense_frictional", f, dense(src, f, "0.5"));
        add(smooth, "dense_frictionless", f, dense(src, f, "0.0"));
        if (f <= 1.2) // beyond, the radius expansion bursts at once
            add(shear, "sheared", f, sheared(src, f));
    }

    Chart chart;
    chart.title = "Where the explicit step fails: stability checks against dt / T_R";
    chart.x_label = "time step / Rayleigh time of the smallest particle";
    chart.y_label = "fraction of the run completed before a check stopped it";
    chart.series = {frictional, smooth, shear};
    const std::filesystem::path svg = out / "stability.svg";
    std::ofstream(svg) << chart_svg(chart);
    if (png) {
        try {
            svg_to_png(svg, out / "stability.png");
        } catch (const std::exception& e) {
            std::fprintf(stderr, "%s\n", e.what());
            return 1;
        }
    }
    return 0;
}
