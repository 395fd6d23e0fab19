#include "apps/replay.hpp"
#include "engine/errors.hpp"
#include "io/number_text.hpp"
#include "io/run_outputs.hpp"
#include "io/vtk.hpp"

#include <charconv>

namespace crumble {

namespace {

// The recorded per-particle columns of a CSV row, after frame, time, id,
// parent and generation.
std::vector<std::string> csv_header(const FrameFields& f) {
    std::vector<std::string> h{"frame", "time", "id", "parent", "generation",
                               "x",     "y",    "z",  "radius"};
    for (const char* n : optional_column_names(f))
        h.push_back(n);
    return h;
}

std::string joined(const std::vector<std::string>& names) {
    std::string s;
    for (const std::string& n : names)
        s += (s.empty() ? "" : ",") + n;
    return s + '\n';
}

void csv_rows(std::string& s, std::size_t k, const Frame& f, const FrameFields& fields) {
    const auto put = [&](double v) {
        s += ',';
        put_number(s, v);
    };
    for (std::size_t i = 0; i < f.size(); ++i) {
        put_number(s, std::uint64_t{k});
        put(f.time);
        s += ',';
        put_number(s, f.id[i]);
        s += ',';
        if (f.parent_of(i) != no_parent)
            put_number(s, f.parent_of(i));
        s += ',';
        put_number(s, std::uint64_t{f.generation_of(i)});
        put(f.position.x[i]), put(f.position.y[i]), put(f.position.z[i]), put(f.radius[i]);
        if (fields.velocity)
            put(f.velocity.x[i]), put(f.velocity.y[i]), put(f.velocity.z[i]);
        if (fields.spin)
            put(f.spin.x[i]), put(f.spin.y[i]), put(f.spin.z[i]);
        if (fields.stress)
            for (const auto* c : {&f.stress.xx, &f.stress.yy, &f.stress.zz, &f.stress.xy,
                                  &f.stress.xz, &f.stress.yz})
                put((*c)[i]);
        if (fields.q)
            put(f.q[i]);
        if (fields.strength)
            put(f.strength[i]);
        s += '\n';
    }
}

// One particle's history: time,x,y,z,vx,vy,vz,wx,wy,wz,radius (velocity, spin when recorded).
std::string particle_history(TrajectoryReader& reader, std::uint64_t id) {
    const FrameFields& fields = reader.header().fields;
    std::string s = "time,x,y,z";
    if (fields.velocity)
        s += ",vx,vy,vz";
    if (fields.spin)
        s += ",wx,wy,wz";
    s += ",radius\n";
    bool seen = false;
    for (std::size_t k = 0; k < reader.frames(); ++k) {
        const Frame f = reader.frame(k);
        const auto i = f.find(id);
        if (!i)
            continue;
        seen = true;
        put_number(s, f.time);
        for (double v : {f.position.x[*i], f.position.y[*i], f.position.z[*i]}) {
            s += ',';
            put_number(s, v);
        }
        if (fields.velocity)
            for (double v : {f.velocity.x[*i], f.velocity.y[*i], f.velocity.z[*i]})
                s += ',', put_number(s, v);
        if (fields.spin)
            for (double v : {f.spin.x[*i], f.spin.y[*i], f.spin.z[*i]})
                s += ',', put_number(s, v);
        s += ',';
        put_number(s, f.radius[*i]);
        s += '\n';
    }
    if (!seen)
        throw InputError("--particle: particle " + std::to_string(id) +
                         " is in no frame of the trajectory");
    return s;
}

std::pair<std::size_t, std::size_t> frame_range(const TrajectoryReader& reader,
                                                const std::string& text) {
    const auto colon = text.find(':');
    if (colon == std::string::npos)
        throw InputError("--frames: expected FIRST:LAST (frame numbers or \"last\"), got '" + text +
                         "'");
    const std::size_t first = frame_number(reader, text.substr(0, colon));
    const std::size_t last = frame_number(reader, text.substr(colon + 1));
    if (first > last)
        throw InputError("--frames: the first frame comes after the last ('" + text + "')");
    return {first, last};
}

void export_vtk_series(TrajectoryReader& reader, std::size_t first, std::size_t last,
                       const std::filesystem::path& pvd) {
    std::vector<std::pair<double, std::string>> datasets;
    for (std::size_t k = first; k <= last; ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "_%06zu.vtp", k);
        const std::string file = pvd.stem().string() + name;
        const Frame f = reader.frame(k);
        write_atomically(pvd.parent_path() / file,
                         [&](std::ostream& out) { write_vtp(out, f, reader.header().fields); });
        datasets.emplace_back(f.time, file);
    }
    write_atomically(pvd, [&](std::ostream& out) { write_pvd(out, datasets); });
}

} // namespace

int replay_export(const std::filesystem::path& file, const ExportOptions& o) {
    if (o.format != "csv" && o.format != "vtk")
        throw InputError("--format: expected csv or vtk, got '" + o.format + "'");
    if (!o.frame.empty() + !o.frames.empty() + o.particle.has_value() != 1)
        throw InputError(
            "export: give exactly one of --frame N, --frames FIRST:LAST and --particle ID");
    TrajectoryReader reader(file);
    const FrameFields& fields = reader.header().fields;
    if (o.particle) {
        if (o.format != "csv")
            throw InputError("--particle: a particle's history is exported as csv only");
        const std::string s = particle_history(reader, *o.particle);
        write_atomically(o.output, [&](std::ostream& out) { out << s; });
        return 0;
    }
    const auto [first, last] =
        o.frame.empty() ? frame_range(reader, o.frames)
                        : std::pair{frame_number(reader, o.frame), frame_number(reader, o.frame)};
    if (o.format == "vtk" && first != last) {
        if (o.output.extension() != ".pvd")
            throw InputError(
                "--frames with --format vtk: -o must name the .pvd collection (-o run.pvd)");
        export_vtk_series(reader, first, last, o.output);
        return 0;
    }
    if (o.format == "vtk") {
        const Frame f = reader.frame(first);
        write_atomically(o.output, [&](std::ostream& out) { write_vtp(out, f, fields); });
        return 0;
    }
    // Decode everything before writing: a damaged frame leaves no half file.
    std::string s = joined(csv_header(fields));
    for (std::size_t k = first; k <= last; ++k)
        csv_rows(s, k, reader.frame(k), fields);
    write_atomically(o.output, [&](std::ostream& out) { out << s; });
    return 0;
}

} // namespace crumble
