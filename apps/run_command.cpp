#include "apps/run_command.hpp"

#include "apps/build_info.hpp"
#include "apps/progress.hpp"
#include "engine/simulation.hpp"
#include "io/run_outputs.hpp"
#include "io/scene.hpp"

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <chrono>
#include <cmath>
#include <optional>

namespace crumble {

namespace {

std::uint64_t steps_per(double interval, double dt) {
    return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(interval / dt)));
}

} // namespace

int run_command(const RunOptions& o) {
    const Scene scene = load_scene(o.scene, o.overrides);
    const int threads = o.threads > 0 ? o.threads : tbb::info::default_concurrency();
    tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(threads));
    Simulation sim(scene.world);
    const TrajectoryHeader header = trajectory_header(scene, sim);

    const std::filesystem::path dir =
        o.output.empty() ? std::filesystem::path("out") / o.scene.stem() : o.output;
    prepare_output_dir(dir, o.force);

    const double dt = sim.dt();
    const std::uint64_t total =
        scene.steps ? *scene.steps
                    : std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(*scene.duration / dt - 1e-9)));
    const std::uint64_t series_every =
        scene.output.series_every > 0 ? steps_per(scene.output.series_every, dt)
                                      : std::max<std::uint64_t>(1, total / 200);
    const std::uint64_t frame_every = scene.output.every > 0 ? steps_per(scene.output.every, dt) : 0;

    CsvWriter series(dir / "series.csv", series_header(sim));
    // Written under its .partial name; a run killed on the way leaves that
    // file, whose complete frames and events all read back.
    const std::filesystem::path trajectory_path = dir / "trajectory.crumble";
    const std::filesystem::path trajectory_partial = dir / "trajectory.crumble.partial";
    std::optional<TrajectoryWriter> trajectory;
    if (frame_every)
        trajectory.emplace(trajectory_partial, header);
    std::uint64_t breakages = 0;
    double trajectory_seconds = 0.0; // capture, compression and write, for docs/performance.md
    const auto record = [&] {
        const std::vector<BreakageEvent> events = sim.take_breakage_events();
        breakages += events.size();
        if (trajectory)
            trajectory->append_events(events);
        if (sim.steps() % series_every == 0 || sim.steps() == total)
            series.row(series_row(sim));
        if (trajectory && (sim.steps() % frame_every == 0 || sim.steps() == total)) {
            const auto t0 = std::chrono::steady_clock::now();
            trajectory->append_frame(capture_frame(sim, header.fields));
            trajectory_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        }
    };

    const std::size_t particles_initial = sim.particles().size();
    nlohmann::json summary = {{"scene", o.scene.string()},
                              {"threads", threads},
                              {"dt", dt},
                              {"dt_source", scene.world.dt ? "fixed" : "auto"},
                              {"rayleigh_time", sim.smallest_rayleigh_time()},
                              {"particles_initial", particles_initial},
                              {"build", build_info()}};
    ProgressBar progress(total, particles_initial);
    const auto start = std::chrono::steady_clock::now();
    record();
    for (std::uint64_t s = 0; s < total; ++s) {
        sim.step();
        record();
        progress.update(sim.steps());
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    series.commit();
    if (trajectory) {
        trajectory->finish();
        std::filesystem::rename(trajectory_partial, trajectory_path);
    }
    summary["status"] = "completed";
    summary["steps"] = sim.steps();
    summary["simulated_time"] = sim.time();
    summary["wall_seconds"] = wall;
    summary["particle_steps_per_second"] =
        wall > 0 ? static_cast<double>(particles_initial) * static_cast<double>(sim.steps()) / wall : 0.0;
    summary["particles_final"] = sim.particles().size();
    summary["contacts_final"] = sim.touching_contacts();
    summary["neighbor_rebuilds"] = sim.broad_phase().rebuilds();
    summary["breakages"] = breakages;
    summary["frames"] = trajectory ? trajectory->frames() : 0;
    if (trajectory) {
        summary["trajectory_bytes"] = trajectory->bytes();
        summary["trajectory_seconds"] = trajectory_seconds;
    }
    write_json(dir / "summary.json", summary);
    return 0;
}

} // namespace crumble
