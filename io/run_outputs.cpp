#include "io/run_outputs.hpp"

#include "engine/errors.hpp"

#include <cstdio>
#include <numbers>

namespace crumble {

namespace {

const char* const run_files[] = {"summary.json", "series.csv", "frames.csv", "trajectory.crumble"};

bool moving(const WallDef& w) {
    return w.velocity.x != 0.0 || w.velocity.y != 0.0 || w.velocity.z != 0.0 || w.servo;
}
bool resizing(const WallDef& w) {
    return w.kind == WallKind::cylinder && (w.radial_velocity != 0.0 || w.servo);
}

} // namespace

void prepare_output_dir(const std::filesystem::path& dir, bool force) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
        throw InputError(dir.string() + ": output path exists and is not a directory");
    bool previous = false;
    for (const char* f : run_files)
        previous |= fs::exists(dir / f, ec);
    if (previous && !force)
        throw InputError(dir.string() + ": holds a previous run (summary.json, series.csv or "
                                        "frames.csv); choose another -o or pass --force to replace it");
    fs::create_directories(dir, ec);
    if (ec)
        throw InputError(dir.string() + ": cannot create output directory: " + ec.message());
    for (const char* f : run_files)
        fs::remove(dir / f, ec);
}

CsvWriter::CsvWriter(const std::filesystem::path& path, const std::vector<std::string>& header)
    : path_(path), partial_(path.string() + ".partial"), out_(partial_) {
    if (!out_)
        throw InputError(partial_.string() + ": cannot write");
    out_.precision(17);
    for (std::size_t k = 0; k < header.size(); ++k)
        out_ << (k ? "," : "") << header[k];
    out_ << '\n';
}

void CsvWriter::row(const std::vector<double>& values) {
    for (std::size_t k = 0; k < values.size(); ++k)
        out_ << (k ? "," : "") << values[k];
    out_ << '\n';
}

void CsvWriter::commit() {
    out_.close();
    if (!out_)
        throw std::runtime_error(partial_.string() + ": write failed");
    std::filesystem::rename(partial_, path_);
}

std::vector<std::string> series_header(const Simulation& sim) {
    std::vector<std::string> h{"time",          "step",          "dt",
                               "particles",     "contacts",      "kinetic_energy",
                               "rotational_energy", "elastic_energy", "max_overlap_ratio",
                               "rebuilds"};
    if (sim.breakable())
        h.insert(h.end(), {"breakages", "originals_broken", "broken_mass_fraction", "surface_area"});
    for (const WallDef& w : sim.walls()) {
        for (const char* c : {"_fx", "_fy", "_fz"})
            h.push_back("wall_" + w.name + c);
        if (moving(w))
            for (const char* c : {"_x", "_y", "_z"})
                h.push_back("wall_" + w.name + c);
        if (resizing(w))
            h.push_back("wall_" + w.name + "_radius");
    }
    return h;
}

std::vector<double> series_row(const Simulation& sim) {
    const Energies e = sim.energies();
    std::vector<double> r{sim.time(),
                          static_cast<double>(sim.steps()),
                          sim.dt(),
                          static_cast<double>(sim.particles().size()),
                          static_cast<double>(sim.touching_contacts()),
                          e.translational,
                          e.rotational,
                          e.elastic,
                          sim.max_overlap_ratio(),
                          static_cast<double>(sim.broad_phase().rebuilds())};
    if (sim.breakable()) {
        double area = 0.0;
        for (double radius : sim.particles().radius)
            area += 4.0 * std::numbers::pi * radius * radius;
        r.insert(r.end(), {static_cast<double>(sim.breakages()),
                           static_cast<double>(sim.originals_broken()), sim.broken_mass_fraction(), area});
    }
    for (std::size_t w = 0; w < sim.walls().size(); ++w) {
        const Vec3 f = sim.wall_force(w);
        r.insert(r.end(), {f.x, f.y, f.z});
        const WallDef& wall = sim.walls()[w];
        if (moving(wall))
            r.insert(r.end(), {wall.point.x, wall.point.y, wall.point.z});
        if (resizing(wall))
            r.push_back(wall.radius);
    }
    return r;
}

std::vector<std::string> frame_header(const Scene& scene) {
    std::vector<std::string> h{"frame", "time", "id", "x", "y", "z", "radius"};
    for (const std::string& f : scene.output.fields) {
        if (f == "velocity")
            h.insert(h.end(), {"vx", "vy", "vz"});
        else if (f == "spin")
            h.insert(h.end(), {"wx", "wy", "wz"});
        else if (f == "stress")
            h.insert(h.end(), {"sxx", "syy", "szz", "sxy", "sxz", "syz"});
        else if (f == "q")
            h.push_back("q");
    }
    return h;
}

void write_frame(CsvWriter& out, const Scene& scene, const Simulation& sim, std::uint64_t frame) {
    const Particles& p = sim.particles();
    std::vector<double> row;
    for (std::size_t i = 0; i < p.size(); ++i) {
        row = {static_cast<double>(frame), sim.time(), static_cast<double>(p.id[i]),
               p.position.x[i], p.position.y[i], p.position.z[i], p.radius[i]};
        for (const std::string& f : scene.output.fields) {
            if (f == "velocity")
                row.insert(row.end(), {p.velocity.x[i], p.velocity.y[i], p.velocity.z[i]});
            else if (f == "spin")
                row.insert(row.end(), {p.spin.x[i], p.spin.y[i], p.spin.z[i]});
            else if (f == "stress")
                row.insert(row.end(), {p.stress.xx[i], p.stress.yy[i], p.stress.zz[i],
                                       p.stress.xy[i], p.stress.xz[i], p.stress.yz[i]});
            else if (f == "q")
                row.push_back(p.octahedral_shear[i]);
        }
        out.row(row);
    }
}

void write_json(const std::filesystem::path& path, const nlohmann::json& value) {
    const std::filesystem::path partial = path.string() + ".partial";
    {
        std::ofstream out(partial);
        out << value.dump(2) << '\n';
        if (!out)
            throw std::runtime_error(partial.string() + ": write failed");
    }
    std::filesystem::rename(partial, path);
}

} // namespace crumble
