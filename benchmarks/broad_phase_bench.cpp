// Cost per particle-step of the two broad-phase grids against the size ratio
// (docs/performance.md, "Broad phase against the size ratio"). For each ratio
// d_max/d_min and each grid it packs the same power-law specimen (random
// sequential addition in a walled box, N(> d) ~ d^-D), sets it moving, and
// times
//   - a run of `--steps` steps with the engine's defaults (automatic time
//     step, skin 0.2 r_min, rebuilds when a particle has moved half the skin),
//   - rebuilds of the neighbour list alone, on the moved specimen.
// Times are the process's CPU time, at one thread by default: the
// development machine is shared, and CPU time is what contention disturbs
// least. Medians of `--repeats` runs go to DIR/broad_phase.csv; the charts to
// DIR/broad-phase-step.svg and DIR/broad-phase-rebuild.svg (and .png through
// rsvg-convert). Usage:
//   crumble_broad_phase_bench [--count N] [--steps S] [--repeats R] [--threads T]
//                             [--dimension D] [--solid-fraction F] [--ratios 1,4,16]
//                             [--out DIR]

#include "engine/simulation/simulation.hpp"
#include "io/scene.hpp"
#include "io/svg_chart.hpp"

#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

using namespace crumble;

namespace {

struct Options {
    int count = 20000;
    int steps = 1500;
    int repeats = 3;
    int threads = 1;
    double dimension = 1.5;
    // Of the box: random sequential addition of one size jams near 0.35.
    double solid_fraction = 0.3;
    std::vector<double> ratios{1, 4, 16, 64, 400};
    std::filesystem::path out = ".";
};

constexpr double r_max = 0.002; // m: the 4 mm grain

// Mean of r^3 of the power law N(> r) ~ r^-D on [r_min, r_max], to size the
// box for the solid fraction.
double mean_cube(double r_min, double dimension) {
    if (r_min == r_max)
        return r_max * r_max * r_max;
    const double tail = std::pow(r_max / r_min, -dimension);
    const double d = dimension;
    const double integral = std::abs(d - 3.0) < 1e-12
                                ? std::log(r_max / r_min)
                                : (std::pow(r_max, 3.0 - d) - std::pow(r_min, 3.0 - d)) / (3.0 - d);
    return d * std::pow(r_min, d) / (1.0 - tail) * integral;
}

std::string scene_text(const Options& o, double ratio, const std::string& grid) {
    const double r_min = r_max / ratio;
    const double volume = o.count * 4.0 / 3.0 * std::numbers::pi * mean_cube(r_min, o.dimension);
    const double side = std::cbrt(volume / o.solid_fraction);
    std::ostringstream s;
    s.precision(17);
    s << "[run]\nsteps = " << o.steps << "\nseed = 7\n"
      << "[neighbor]\ngrid = \"" << grid << "\"\n"
      << "[material.sand]\nshear_modulus = 28e9\npoisson = 0.25\ndensity = 2650.0\n"
      << "friction = 0.5\ndamping = \"viscous\"\nrestitution = 0.5\n"
      << "[[random_packing]]\nmaterial = \"sand\"\ncount = " << o.count << "\n";
    if (ratio == 1.0)
        s << "radius = " << r_max << "\n";
    else
        s << "radius_min = " << r_min << "\nradius_max = " << r_max
          << "\nsize_distribution = \"power_law\"\nfractal_dimension = " << o.dimension << "\n";
    s << "region = \"box\"\nbox_min = [0.0, 0.0, 0.0]\nbox_max = [" << side << ", " << side << ", "
      << side << "]\nrandom_speed = 1.0\n";
    // Six plane walls on the faces of the box, normals inwards.
    for (int axis = 0; axis < 3; ++axis)
        for (double face : {0.0, side}) {
            double point[3] = {0.0, 0.0, 0.0}, normal[3] = {0.0, 0.0, 0.0};
            point[axis] = face;
            normal[axis] = face == 0.0 ? 1.0 : -1.0;
            s << "[[wall]]\nkind = \"plane\"\nmaterial = \"sand\"\npoint = [" << point[0] << ", "
              << point[1] << ", " << point[2] << "]\nnormal = [" << normal[0] << ", " << normal[1]
              << ", " << normal[2] << "]\n";
        }
    return s.str();
}

struct Measurement {
    double drawn_ratio = 0.0;
    std::size_t particles = 0, pairs = 0, contacts = 0;
    std::uint64_t rebuilds = 0;
    double step_ns = 0.0;    // per particle-step, rebuilds included
    double rebuild_ns = 0.0; // per particle, one rebuild
};

double cpu_seconds() {
    timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

Measurement measure(const Options& o, double ratio, const std::string& grid) {
    const Scene scene = parse_scene(scene_text(o, ratio, grid), "bench.toml", ".", {});
    Simulation sim(scene.world);
    Measurement m;
    const Particles& p = sim.particles();
    m.particles = p.size();
    const auto [lo, hi] = std::minmax_element(p.radius.begin(), p.radius.end());
    m.drawn_ratio = *hi / *lo;

    const std::uint64_t rebuilds_before = sim.broad_phase().rebuilds();
    const double start = cpu_seconds();
    for (int s = 0; s < o.steps; ++s)
        sim.step();
    m.step_ns = (cpu_seconds() - start) * 1e9 / (static_cast<double>(o.steps) * m.particles);
    m.rebuilds = sim.broad_phase().rebuilds() - rebuilds_before;
    m.pairs = sim.broad_phase().pairs().size();
    m.contacts = sim.touching_contacts();

    BroadPhase bp(BroadPhaseSettings{sim.broad_phase().skin(), 0, sim.broad_phase().grid()});
    PairContacts pair_contacts;
    ContactColumns wall_contacts;
    int builds = 0;
    const double build_start = cpu_seconds();
    do {
        bp.rebuild(p, {}, pair_contacts, wall_contacts);
        ++builds;
    } while (cpu_seconds() - build_start < 0.3 && builds < 50);
    m.rebuild_ns =
        (cpu_seconds() - build_start) * 1e9 / (builds * static_cast<double>(m.particles));
    return m;
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

void write_chart(const Chart& chart, const std::filesystem::path& svg) {
    std::ofstream(svg) << chart_svg(chart);
    std::filesystem::path png = svg;
    png.replace_extension(".png");
    try {
        svg_to_png(svg, png);
    } catch (const std::exception& e) {
        std::cerr << e.what() << "; " << svg << " written without a PNG\n";
    }
}

Options parse(int argc, char** argv) {
    Options o;
    for (int a = 1; a + 1 < argc; a += 2) {
        const std::string key = argv[a], value = argv[a + 1];
        if (key == "--count")
            o.count = std::stoi(value);
        else if (key == "--steps")
            o.steps = std::stoi(value);
        else if (key == "--repeats")
            o.repeats = std::stoi(value);
        else if (key == "--threads")
            o.threads = std::stoi(value);
        else if (key == "--solid-fraction")
            o.solid_fraction = std::stod(value);
        else if (key == "--dimension")
            o.dimension = std::stod(value);
        else if (key == "--out")
            o.out = value;
        else if (key == "--ratios") {
            o.ratios.clear();
            std::stringstream list(value);
            for (std::string r; std::getline(list, r, ',');)
                o.ratios.push_back(std::stod(r));
        } else {
            std::cerr << "unknown option " << key << "\n";
            std::exit(2);
        }
    }
    return o;
}

} // namespace

int main(int argc, char** argv) {
    const Options o = parse(argc, argv);
    tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(o.threads));
    std::filesystem::create_directories(o.out);
    std::ofstream csv(o.out / "broad_phase.csv");
    csv << "ratio,drawn_ratio,grid,particles,candidate_pairs,touching_contacts,steps,rebuilds,"
           "ns_per_particle_step,ns_per_particle_rebuild,spread_step_lo,spread_step_hi\n";
    Chart step{"Cost per particle-step, power law D = " + std::to_string(o.dimension).substr(0, 4),
               "log10 size ratio d_max/d_min",
               "log10 ns per particle-step",
               {}};
    Chart rebuild{"Neighbour-list rebuild",
                  "log10 size ratio d_max/d_min",
                  "log10 ns per particle per rebuild",
                  {}};
    for (const std::string grid : {"single", "hierarchical"}) {
        ChartSeries s{grid, {}, {}}, r{grid, {}, {}};
        for (double ratio : o.ratios) {
            std::vector<double> steps, builds;
            Measurement m;
            for (int k = 0; k < o.repeats; ++k) {
                m = measure(o, ratio, grid);
                steps.push_back(m.step_ns);
                builds.push_back(m.rebuild_ns);
            }
            const double step_ns = median(steps), rebuild_ns = median(builds);
            csv << ratio << "," << m.drawn_ratio << "," << grid << "," << m.particles << ","
                << m.pairs << "," << m.contacts << "," << o.steps << "," << m.rebuilds << ","
                << step_ns << "," << rebuild_ns << ","
                << *std::min_element(steps.begin(), steps.end()) << ","
                << *std::max_element(steps.begin(), steps.end()) << "\n";
            csv.flush();
            std::cout << grid << " ratio " << ratio << " (drawn " << m.drawn_ratio
                      << "): " << step_ns << " ns/particle-step, " << rebuild_ns
                      << " ns/particle/rebuild, " << m.rebuilds << " rebuilds" << std::endl;
            s.x.push_back(std::log10(m.drawn_ratio));
            s.y.push_back(std::log10(step_ns));
            r.x.push_back(std::log10(m.drawn_ratio));
            r.y.push_back(std::log10(rebuild_ns));
        }
        step.series.push_back(s);
        rebuild.series.push_back(r);
    }
    write_chart(step, o.out / "broad-phase-step.svg");
    write_chart(rebuild, o.out / "broad-phase-rebuild.svg");
    return 0;
}
