#include "apps/replay.hpp"
#include "engine/core/errors.hpp"
#include "io/number_text.hpp"
#include "io/run_outputs.hpp"
#include "io/vtk.hpp"

#include <algorithm>
#include <charconv>
#include <functional>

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

// The optional columns a frame recorded, in the header's order, for the CSV
// and the LAMMPS dump alike.
template <class Put>
void put_recorded_fields(Put& put, const Frame& f, const FrameFields& fields, std::size_t i) {
    if (fields.velocity)
        put(f.velocity.x[i]), put(f.velocity.y[i]), put(f.velocity.z[i]);
    if (fields.spin)
        put(f.spin.x[i]), put(f.spin.y[i]), put(f.spin.z[i]);
    if (fields.stress)
        for (const auto* c :
             {&f.stress.xx, &f.stress.yy, &f.stress.zz, &f.stress.xy, &f.stress.xz, &f.stress.yz})
            put((*c)[i]);
    if (fields.q)
        put(f.q[i]);
    if (fields.strength)
        put(f.strength[i]);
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
        put_recorded_fields(put, f, fields, i);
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

// The frame's contacts: CSV rows after frame and time, the trajectory's
// contact columns.
void contact_rows(std::string& s, std::size_t k, const Frame& f) {
    const ContactFrame& c = f.contacts;
    for (std::size_t i = 0; i < c.size(); ++i) {
        put_number(s, std::uint64_t{k});
        s += ',', put_number(s, f.time);
        s += ',', put_number(s, c.a[i]);
        s += ',', put_number(s, c.b[i]);
        for (double v : {c.normal_force[i], c.tangential_force.x[i], c.tangential_force.y[i],
                         c.tangential_force.z[i]})
            s += ',', put_number(s, v);
        s += '\n';
    }
}

// One LAMMPS text dump snapshot (what OVITO and LAMMPS's read_dump read).
// LAMMPS numbers atoms from 1, and 0 is its "none": id and parent are the
// crumble ids plus one, and the type is the generation plus one.
void lammps_snapshot(std::string& s, const Frame& f, const FrameFields& fields) {
    s += "ITEM: TIMESTEP\n";
    put_number(s, f.step);
    s += "\nITEM: NUMBER OF ATOMS\n";
    put_number(s, std::uint64_t{f.size()});
    // A box that holds every sphere whole; not periodic.
    double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    const std::vector<double>* axes[3] = {&f.position.x, &f.position.y, &f.position.z};
    for (int a = 0; a < 3; ++a)
        for (std::size_t i = 0; i < f.size(); ++i) {
            const double x = (*axes[a])[i], r = f.radius[i];
            lo[a] = i == 0 ? x - r : std::min(lo[a], x - r);
            hi[a] = i == 0 ? x + r : std::max(hi[a], x + r);
        }
    s += "\nITEM: BOX BOUNDS ff ff ff\n";
    for (int a = 0; a < 3; ++a) {
        put_number(s, lo[a]);
        s += ' ';
        put_number(s, hi[a]);
        s += '\n';
    }
    s += "ITEM: ATOMS id type x y z radius parent generation";
    if (fields.velocity)
        s += " vx vy vz";
    if (fields.spin)
        s += " omegax omegay omegaz";
    if (fields.stress)
        s += " sxx syy szz sxy sxz syz";
    if (fields.q)
        s += " q";
    if (fields.strength)
        s += " strength";
    s += '\n';
    const auto put = [&](double v) {
        s += ' ';
        put_number(s, v);
    };
    for (std::size_t i = 0; i < f.size(); ++i) {
        put_number(s, f.id[i] + 1);
        s += ' ';
        put_number(s, std::uint64_t{f.generation_of(i)} + 1);
        put(f.position.x[i]), put(f.position.y[i]), put(f.position.z[i]), put(f.radius[i]);
        s += ' ';
        put_number(s, f.parent_of(i) == no_parent ? 0 : f.parent_of(i) + 1);
        s += ' ';
        put_number(s, std::uint64_t{f.generation_of(i)});
        put_recorded_fields(put, f, fields, i);
        s += '\n';
    }
}

// The .pvd collection: per frame the particles, and the contacts, walls and
// membrane when the trajectory records them, as parts of one series.
void export_vtk_series(TrajectoryReader& reader, std::size_t first, std::size_t last,
                       const std::filesystem::path& pvd, VtkEncoding encoding) {
    const FrameFields& fields = reader.header().fields;
    struct Part {
        const char* name;
        std::function<void(std::ostream&, const Frame&)> write;
    };
    std::vector<Part> parts{{"particles", [&](std::ostream& out, const Frame& f) {
                                 write_particles_vtp(out, f, fields, encoding);
                             }}};
    if (fields.contacts)
        parts.push_back({"contacts", [&](std::ostream& out, const Frame& f) {
                             write_contacts_vtp(out, f, encoding);
                         }});
    const Frame head = reader.frame(first);
    if (!head.boundary.walls.empty())
        parts.push_back({"walls", [&](std::ostream& out, const Frame& f) {
                             write_walls_vtp(out, f, encoding);
                         }});
    if (!head.boundary.membrane_triangles.empty())
        parts.push_back({"membrane", [&](std::ostream& out, const Frame& f) {
                             write_membrane_vtp(out, f, encoding);
                         }});
    std::vector<PvdDataSet> datasets;
    for (std::size_t k = first; k <= last; ++k) {
        const Frame f = k == first ? head : reader.frame(k);
        for (std::size_t p = 0; p < parts.size(); ++p) {
            char number[32];
            std::snprintf(number, sizeof number, "_%06zu.vtp", k);
            const std::string file =
                pvd.stem().string() + (p == 0 ? "" : std::string("_") + parts[p].name) + number;
            write_atomically(pvd.parent_path() / file,
                             [&](std::ostream& out) { parts[p].write(out, f); });
            datasets.push_back({f.time, static_cast<int>(p), parts[p].name, file});
        }
    }
    write_atomically(pvd, [&](std::ostream& out) { write_pvd(out, datasets); });
}

} // namespace

int replay_export(const std::filesystem::path& file, const ExportOptions& o) {
    if (o.format != "csv" && o.format != "vtk" && o.format != "lammps-dump")
        throw InputError("--format: expected csv, vtk or lammps-dump, got '" + o.format + "'");
    if (!o.frame.empty() + !o.frames.empty() + o.particle.has_value() != 1)
        throw InputError(
            "export: give exactly one of --frame N, --frames FIRST:LAST and --particle ID");
    if (o.ascii && o.format != "vtk")
        throw InputError("--ascii: is for --format vtk (whose default is binary)");
    if (o.contacts && o.particle)
        throw InputError("--contacts: exports the contacts of frames, not a particle's history");
    if (o.contacts && o.format == "lammps-dump")
        throw InputError("--contacts: exported as csv or vtk, not lammps-dump");
    TrajectoryReader reader(file);
    const FrameFields& fields = reader.header().fields;
    if (o.contacts && !fields.contacts)
        throw InputError("--contacts: the trajectory records no contacts (the scene's "
                         "output.fields lacks \"contacts\")");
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
    const VtkEncoding encoding = o.ascii ? VtkEncoding::ascii : VtkEncoding::binary;
    if (o.format == "vtk" && o.output.extension() == ".pvd") {
        if (o.contacts)
            throw InputError("--contacts: a .pvd holds the contacts already, as its part "
                             "\"contacts\"; --contacts writes them alone to a .vtp");
        export_vtk_series(reader, first, last, o.output, encoding);
        return 0;
    }
    if (o.format == "vtk") {
        if (first != last)
            throw InputError(
                "--frames with --format vtk: -o must name the .pvd collection (-o run.pvd)");
        const Frame f = reader.frame(first);
        write_atomically(o.output, [&](std::ostream& out) {
            if (o.contacts)
                write_contacts_vtp(out, f, encoding);
            else
                write_particles_vtp(out, f, fields, encoding);
        });
        return 0;
    }
    // Decode everything before writing: a damaged frame leaves no half file.
    std::string s;
    if (o.format == "lammps-dump")
        for (std::size_t k = first; k <= last; ++k)
            lammps_snapshot(s, reader.frame(k), fields);
    else if (o.contacts) {
        s = "frame,time,a,b,fn,ftx,fty,ftz\n";
        for (std::size_t k = first; k <= last; ++k)
            contact_rows(s, k, reader.frame(k));
    } else {
        s = joined(csv_header(fields));
        for (std::size_t k = first; k <= last; ++k)
            csv_rows(s, k, reader.frame(k), fields);
    }
    write_atomically(o.output, [&](std::ostream& out) { out << s; });
    return 0;
}

} // namespace crumble
