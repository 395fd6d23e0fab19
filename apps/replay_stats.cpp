#include "apps/replay.hpp"
#include "engine/errors.hpp"
#include "io/number_text.hpp"
#include "io/run_outputs.hpp"

#include <algorithm>
#include <numbers>

namespace crumble {

namespace {

// Spheres overlapping a wall, as the simulation counts them (a cylinder's
// only between its ends).
std::uint64_t wall_contacts(const Frame& f) {
    std::uint64_t n = 0;
    for (const WallShape& s : f.boundary.walls) {
        WallDef w;
        w.kind = s.kind, w.point = s.point, w.normal = s.normal;
        w.radius = s.radius, w.height = s.height;
        for (std::size_t i = 0; i < f.size(); ++i) {
            WallTouch t;
            const Vec3 c{f.position.x[i], f.position.y[i], f.position.z[i]};
            n += wall_touch(w, c, f.radius[i], 0.0, t) && t.gap < 0.0;
        }
    }
    return n;
}

// One row per frame: what series.csv would say, recomputed from the frames
// and the breakage events up to each frame's time.
std::string series(TrajectoryReader& reader) {
    const std::vector<BreakageEvent> events = reader.events();
    std::string s =
        "frame,time,step,particles,contacts,wall_contacts,breakages,fragments,surface_area,"
        "solid_volume\n";
    std::size_t e = 0;
    for (std::size_t k = 0; k < reader.frames(); ++k) {
        const Frame f = reader.frame(k);
        while (e < events.size() && events[e].time <= f.time)
            ++e;
        double area = 0.0, volume = 0.0;
        std::uint64_t fragments = 0;
        for (std::size_t i = 0; i < f.size(); ++i) {
            const double r = f.radius[i];
            area += 4.0 * std::numbers::pi * r * r;
            volume += sphere_volume(r);
            fragments += f.generation_of(i) > 0;
        }
        put_number(s, std::uint64_t{k});
        s += ',', put_number(s, f.time);
        s += ',', put_number(s, f.step);
        s += ',', put_number(s, std::uint64_t{f.size()});
        // Empty, not 0, where the trajectory does not record them.
        s += ',';
        if (reader.header().fields.contacts)
            put_number(s, std::uint64_t{reader.frame_info(k).contacts});
        s += ',';
        if (f.boundary.recorded)
            put_number(s, wall_contacts(f));
        for (const std::uint64_t v : {std::uint64_t{e}, fragments})
            s += ',', put_number(s, v);
        s += ',', put_number(s, area);
        s += ',', put_number(s, volume);
        s += '\n';
    }
    return s;
}

// The vertical distribution of fragments in frame k (paper Fig. 4b): bins
// over the height the frame's particles span, and the breakages so far by
// the height at which they happened.
std::string height_histogram(TrajectoryReader& reader, std::size_t k, int bins) {
    const Frame f = reader.frame(k);
    if (f.size() == 0)
        throw InputError("--histogram: frame " + std::to_string(k) + " holds no particles");
    const auto [lo_it, hi_it] = std::minmax_element(f.position.z.begin(), f.position.z.end());
    const double lo = *lo_it, hi = *hi_it, width = (hi - lo) / bins;
    const auto bin_of = [&](double z) {
        return width > 0 ? std::clamp(static_cast<int>((z - lo) / width), 0, bins - 1) : 0;
    };
    std::vector<std::uint64_t> particles(bins), fragments(bins), breakages(bins);
    for (std::size_t i = 0; i < f.size(); ++i) {
        ++particles[bin_of(f.position.z[i])];
        fragments[bin_of(f.position.z[i])] += f.generation_of(i) > 0;
    }
    for (const BreakageEvent& e : reader.events())
        if (e.time <= f.time)
            ++breakages[bin_of(e.position.z)];
    std::string s = "z_low,z_high,particles,fragments,breakages\n";
    for (int b = 0; b < bins; ++b) {
        put_number(s, lo + b * width);
        s += ',', put_number(s, lo + (b + 1) * width);
        for (const std::uint64_t v : {particles[b], fragments[b], breakages[b]})
            s += ',', put_number(s, v);
        s += '\n';
    }
    return s;
}

} // namespace

int replay_stats(const std::filesystem::path& file, const StatsOptions& o) {
    TrajectoryReader reader(file);
    const std::string s =
        o.histogram_frame
            ? height_histogram(reader, frame_number(reader, *o.histogram_frame), o.bins)
            : series(reader);
    write_atomically(o.output, [&](std::ostream& out) { out << s; });
    return 0;
}

} // namespace crumble
