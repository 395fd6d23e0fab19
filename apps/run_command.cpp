#include "apps/run_command.hpp"

#include "apps/build_info.hpp"
#include "apps/progress.hpp"
#include "engine/oedometer.hpp"
#include "engine/simulation.hpp"
#include "io/run_outputs.hpp"
#include "io/scene.hpp"

#include <tbb/global_control.h>
#include <tbb/info.h>

#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>

namespace crumble {

namespace {

std::uint64_t steps_per(double interval, double dt) {
    return std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::llround(interval / dt)));
}

double total_mass(const Simulation& sim) {
    double m = 0.0;
    for (double x : sim.particles().mass)
        m += x;
    return m;
}

// A plain run: `total` steps, series rows and frames at their cadences.
// Returns the particle-steps done.
double run_plain(const Scene& scene, Simulation& sim, const std::filesystem::path& dir,
                 std::uint64_t& frames_written) {
    const double dt = sim.dt();
    const std::uint64_t total =
        scene.steps ? *scene.steps
                    : std::max<std::uint64_t>(
                          1, static_cast<std::uint64_t>(std::ceil(*scene.duration / dt - 1e-9)));
    const std::uint64_t series_every = scene.output.series_every > 0
                                           ? steps_per(scene.output.series_every, dt)
                                           : std::max<std::uint64_t>(1, total / 200);
    const std::uint64_t frame_every = scene.output.every > 0 ? steps_per(scene.output.every, dt) : 0;

    CsvWriter series(dir / "series.csv", series_header(sim));
    std::optional<CsvWriter> frames;
    if (frame_every)
        frames.emplace(dir / "frames.csv", frame_header(scene));
    const auto record = [&](std::uint64_t s) {
        if (s % series_every == 0 || s == total) {
            series.row(series_row(sim));
            series.flush();
        }
        if (frames && (s % frame_every == 0 || s == total))
            write_frame(*frames, scene, sim, frames_written++);
    };
    ProgressBar progress(total);
    double work = 0.0;
    record(0);
    for (std::uint64_t s = 1; s <= total; ++s) {
        sim.step();
        work += static_cast<double>(sim.particles().size());
        record(s);
        progress.update(s, work);
    }
    series.commit();
    if (frames)
        frames->commit();
    return work;
}

// The oedometer protocol: one series row per stress stage. Returns the particle-steps done.
double run_oedometer_protocol(const Scene& scene, Simulation& sim, const std::filesystem::path& dir) {
    const OedometerDef& def = *scene.oedometer;
    CsvWriter series(dir / "series.csv",
                     {"stage", "target_stress", "vertical_stress", "height", "void_ratio", "settled",
                      "particles", "breakages", "originals_broken", "broken_mass_fraction",
                      "surface_area", "step", "time", "dt"});
    ProgressBar progress(def.stresses.size());
    std::uint64_t stage = 0;
    double work = 0.0;
    run_oedometer(
        sim, def,
        [&](const OedometerStage& st) {
            double area = 0.0;
            for (double r : sim.particles().radius)
                area += 4.0 * std::numbers::pi * r * r;
            series.row({static_cast<double>(stage++), st.target_stress, st.stress, st.height,
                        st.void_ratio, st.settled ? 1.0 : 0.0,
                        static_cast<double>(sim.particles().size()),
                        static_cast<double>(sim.breakages()),
                        static_cast<double>(sim.originals_broken()), sim.broken_mass_fraction(), area,
                        static_cast<double>(st.steps), st.time, sim.dt()});
            series.flush();
            progress.update(stage, work);
        },
        [&] {
            work += static_cast<double>(sim.particles().size());
            progress.update(stage, work);
        });
    series.commit();
    return work;
}

// The triaxial protocol: one series row per strain increment; stage reports
// in summary.json.
double run_triaxial_protocol(const Scene& scene, const std::filesystem::path& dir,
                             nlohmann::json& summary, std::uint64_t& steps, std::size_t& particles) {
    const TriaxialDef& def = *scene.triaxial;
    CsvWriter series(dir / "series.csv", triaxial_columns());
    const auto increments =
        static_cast<std::uint64_t>(std::ceil(def.axial_strain_max / def.strain_increment - 1e-9));
    ProgressBar progress(increments);
    std::uint64_t done = 0;
    double work = 0.0;
    TriaxialCallbacks cb;
    cb.on_stage = [&](const std::string& stage, const std::string& report) {
        summary["stages"][stage] = report;
        if (isatty(STDERR_FILENO))
            std::fprintf(stderr, "\r%s: %s\n", stage.c_str(), report.c_str());
    };
    cb.on_row = [&](const TriaxialRow& row) {
        series.row(triaxial_values(row));
        series.flush();
        progress.update(++done, work);
        steps = row.step;
        particles = row.particles;
        summary["breakages"] = row.breakages;
        summary["originals_broken"] = row.originals_broken;
        summary["broken_mass_fraction"] = row.broken_mass_fraction;
        summary["void_ratio_final"] = row.void_ratio;
        summary["axial_strain_final"] = row.axial_strain;
        summary["simulated_time"] = row.time;
    };
    cb.on_step = [&](const Simulation& sim) {
        work += static_cast<double>(sim.particles().size());
        progress.update(done, work);
    };
    run_triaxial(scene.world, def, cb);
    series.commit();
    return work;
}

} // namespace

int run_command(const RunOptions& o) {
    const Scene scene = load_scene(o.scene, o.overrides);
    const int threads = o.threads > 0 ? o.threads : tbb::info::default_concurrency();
    tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(threads));
    const std::filesystem::path out_dir =
        o.output.empty() ? std::filesystem::path("out") / o.scene.stem() : o.output;
    if (scene.triaxial) {
        check_triaxial(scene.world, *scene.triaxial);
        prepare_output_dir(out_dir, o.force);
        nlohmann::json summary = {{"scene", o.scene.string()}, {"threads", threads}, {"build", build_info()},
                                  {"protocol", "triaxial"}, {"particles_initial", scene.triaxial->grains}};
        std::uint64_t steps = 0;
        std::size_t particles = 0;
        const auto start = std::chrono::steady_clock::now();
        const double work = run_triaxial_protocol(scene, out_dir, summary, steps, particles);
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        summary["status"] = "completed";
        summary["steps"] = steps;
        summary["wall_seconds"] = wall;
        summary["particle_steps_per_second"] = wall > 0 ? work / wall : 0.0;
        summary["particles_final"] = particles;
        write_json(out_dir / "summary.json", summary);
        return 0;
    }
    Simulation sim(scene.world);

    const std::filesystem::path& dir = out_dir;
    prepare_output_dir(dir, o.force);

    const std::size_t particles_initial = sim.particles().size();
    const double mass_initial = total_mass(sim);
    nlohmann::json summary = {{"scene", o.scene.string()},
                              {"threads", threads},
                              {"dt", sim.dt()},
                              {"dt_source", scene.world.dt ? "fixed" : "auto"},
                              {"rayleigh_time", sim.smallest_rayleigh_time()},
                              {"particles_initial", particles_initial},
                              {"build", build_info()}};
    std::uint64_t frames = 0;
    const auto start = std::chrono::steady_clock::now();
    const double work =
        scene.oedometer ? run_oedometer_protocol(scene, sim, dir) : run_plain(scene, sim, dir, frames);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    summary["status"] = "completed";
    summary["steps"] = sim.steps();
    summary["simulated_time"] = sim.time();
    summary["dt_final"] = sim.dt();
    summary["wall_seconds"] = wall;
    summary["particle_steps_per_second"] = wall > 0 ? work / wall : 0.0;
    summary["particles_final"] = sim.particles().size();
    summary["contacts_final"] = sim.touching_contacts();
    summary["neighbor_rebuilds"] = sim.broad_phase().rebuilds();
    summary["frames"] = frames;
    summary["breakages"] = sim.breakages();
    if (sim.breakable()) {
        summary["originals_broken"] = sim.originals_broken();
        summary["broken_mass_fraction"] = sim.broken_mass_fraction();
        summary["particles_by_generation"] = sim.particles_by_generation();
        if (sim.breakage_settings().density_scaling)
            summary["density_scaling"] = {{"on", true},
                                          {"mass_added_fraction", total_mass(sim) / mass_initial - 1.0}};
    }
    write_json(dir / "summary.json", summary);
    return 0;
}

} // namespace crumble
