#include "io/checkpoint.hpp"

#include "engine/errors.hpp"
#include "io/trajectory_codec.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <type_traits>

#include <fcntl.h>
#include <unistd.h>

namespace crumble {

namespace {

using codec::Bytes;

constexpr char magic[8] = {'C', 'R', 'M', 'B', 'C', 'K', 'P', '\n'};

// Columns go out as their bytes: a checkpoint is read back by the same
// kind of machine (little-endian, IEEE-754), which the header's byte-order
// word checks.
class Out {
public:
    Bytes bytes;
    template <class T> void value(const T& v) {
        static_assert(std::is_trivially_copyable_v<T>);
        const auto* b = reinterpret_cast<const unsigned char*>(&v);
        bytes.insert(bytes.end(), b, b + sizeof(T));
    }
    template <class T> void column(const std::vector<T>& c) {
        static_assert(std::is_trivially_copyable_v<T>);
        value(static_cast<std::uint64_t>(c.size()));
        const auto* b = reinterpret_cast<const unsigned char*>(c.data());
        bytes.insert(bytes.end(), b, b + c.size() * sizeof(T));
    }
    void column(const Vec3Column& c) { column(c.x), column(c.y), column(c.z); }
    void text(const std::string& s) { column(std::vector<char>(s.begin(), s.end())); }
};

class In {
public:
    In(const Bytes& b, std::string path) : bytes_(b), path_(std::move(path)) {}
    template <class T> void value(T& v) {
        need(sizeof(T));
        std::memcpy(&v, bytes_.data() + at_, sizeof(T));
        at_ += sizeof(T);
    }
    template <class T> T get() {
        T v{};
        value(v);
        return v;
    }
    template <class T> void column(std::vector<T>& c) {
        const auto n = get<std::uint64_t>();
        if (n > (bytes_.size() - at_) / sizeof(T))
            damaged();
        c.resize(n);
        if (n > 0) // an empty column has no storage to copy into
            std::memcpy(c.data(), bytes_.data() + at_, n * sizeof(T));
        at_ += n * sizeof(T);
    }
    void column(Vec3Column& c) { column(c.x), column(c.y), column(c.z); }
    std::string text() {
        std::vector<char> c;
        column(c);
        return {c.begin(), c.end()};
    }
    bool done() const { return at_ == bytes_.size(); }
    [[noreturn]] void damaged() const {
        throw InputError(path_ + ": damaged checkpoint (its data ends early)");
    }

private:
    void need(std::size_t n) const {
        if (bytes_.size() - at_ < n)
            damaged();
    }
    const Bytes& bytes_;
    std::string path_;
    std::size_t at_ = 0;
};

// Every column of the particle storage, written and read in one order.
template <class Io, class P> void particle_columns(Io& io, P& p) {
    io.column(p.position), io.column(p.velocity), io.column(p.force);
    io.column(p.spin), io.column(p.torque);
    io.column(p.radius), io.column(p.inv_mass), io.column(p.inv_inertia);
    io.column(p.mass), io.column(p.material), io.column(p.id), io.column(p.flags);
    io.column(p.parent), io.column(p.generation), io.column(p.strength);
    for (auto* c :
         {&p.stress.xx, &p.stress.yy, &p.stress.zz, &p.stress.xy, &p.stress.xz, &p.stress.yz})
        io.column(*c);
    io.column(p.octahedral_shear);
}

template <class Io, class C> void contact_columns(Io& io, C& c) {
    io.column(c.shear), io.column(c.force), io.column(c.normal);
    io.column(c.overlap), io.column(c.birth_overlap);
}

template <class Io, class L> void pair_list(Io& io, L& l) {
    io.column(l.offset), io.column(l.first), io.column(l.partner);
    io.column(l.reverse_offset), io.column(l.reverse_pair);
}

template <class Io, class L> void wall_pair_list(Io& io, L& l) {
    io.column(l.offset), io.column(l.particle), io.column(l.wall);
}

// The parts of a wall that change during a run (its name checks that it is
// the same wall).
template <class Io, class W> void wall(Io& io, W& w) {
    io.value(w.point), io.value(w.normal), io.value(w.radius), io.value(w.height);
    io.value(w.velocity), io.value(w.radial_velocity);
}

template <class Io, class S> void scalars(Io& io, S& s) {
    io.value(s.dt), io.value(s.rayleigh_min), io.value(s.time), io.value(s.steps);
    io.value(s.next_id), io.value(s.breakages), io.value(s.originals_broken);
    io.value(s.automatic_breakage), io.value(s.energy_budget);
    io.value(s.pair_contacts.tracks_birth_overlap), io.value(s.wall_contacts.tracks_birth_overlap);
    io.value(s.broad_phase.rebuilds), io.value(s.broad_phase.steps_since_build);
    io.value(s.broad_phase.levels_used);
}

void write_all(int fd, const Bytes& data, const std::string& path) {
    std::size_t done = 0;
    while (done < data.size()) {
        const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            throw std::runtime_error(path + ": write failed: " + std::strerror(errno));
        done += static_cast<std::size_t>(n);
    }
}

void sync_directory(const std::filesystem::path& dir) {
    const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0)
        return; // nothing to make durable on a system that cannot open it
    ::fsync(fd);
    ::close(fd);
}

} // namespace

std::uint64_t scene_hash(const std::string& text) {
    std::uint64_t h = 14695981039346656037ull;
    for (unsigned char c : text)
        h = (h ^ c) * 1099511628211ull;
    return h;
}

void sync_file(const std::filesystem::path& path) {
    FileDescriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
    if (fd.get() < 0 || ::fsync(fd.get()) != 0)
        throw std::runtime_error(path.string() + ": fsync failed: " + std::strerror(errno));
}

void write_checkpoint(const std::filesystem::path& path, const Checkpoint& c) {
    Out out;
    out.bytes.assign(std::begin(magic), std::end(magic));
    out.value(checkpoint_version);
    out.value(std::uint32_t{0x01020304}); // byte order
    out.value(c.scene_hash);
    out.text(c.build);

    const SimulationState& s = c.state;
    scalars(out, s);
    particle_columns(out, s.particles);
    out.value(static_cast<std::uint64_t>(s.walls.size()));
    for (std::size_t w = 0; w < s.walls.size(); ++w) {
        out.text(s.walls[w].name);
        wall(out, s.walls[w]);
        out.value(s.walls[w].servo.has_value());
        out.value(s.walls[w].servo.value_or(WallServo{}));
        out.value(s.wall_loads[w]);
    }
    pair_list(out, s.broad_phase.pairs);
    wall_pair_list(out, s.broad_phase.wall_pairs);
    out.column(s.broad_phase.position_at_build);
    out.column(s.broad_phase.wall_point_at_build);
    out.column(s.broad_phase.wall_radius_at_build);
    contact_columns(out, s.pair_contacts);
    contact_columns(out, s.wall_contacts);

    const RunProgress& r = c.progress;
    out.value(r.step), out.value(r.particle_steps), out.value(r.series_bytes);
    out.value(r.trajectory.has_value());
    if (r.trajectory) {
        out.value(r.trajectory->bytes);
        out.column(r.trajectory->frame_index);
        out.column(r.trajectory->event_index);
        out.value(static_cast<std::uint64_t>(r.trajectory->previous.size()));
        for (const auto& words : r.trajectory->previous)
            out.column(words);
    }
    out.value(codec::crc32(out.bytes.data(), out.bytes.size()));

    // Temporary file, fsync, rename, fsync of the directory: a kill or a
    // power cut leaves the previous checkpoint or this one, whole.
    const std::filesystem::path partial = path.string() + ".partial";
    {
        FileDescriptor fd(::open(partial.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
        if (fd.get() < 0)
            throw std::runtime_error(partial.string() + ": cannot write: " + std::strerror(errno));
        write_all(fd.get(), out.bytes, partial.string());
        if (::fsync(fd.get()) != 0 || !fd.close())
            throw std::runtime_error(partial.string() + ": fsync failed: " + std::strerror(errno));
    }
    std::filesystem::rename(partial, path);
    sync_directory(path.parent_path());
}

Checkpoint read_checkpoint(const std::filesystem::path& path) {
    std::ifstream file(path, std::ios::binary);
    if (!file)
        throw InputError(path.string() + ": no checkpoint to resume from");
    const Bytes bytes((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
    const std::string name = path.string();
    if (bytes.size() < sizeof magic + 4 || !std::equal(std::begin(magic), std::end(magic),
                                                       reinterpret_cast<const char*>(bytes.data())))
        throw InputError(name + ": not a crumble checkpoint");
    std::uint32_t crc = 0;
    std::memcpy(&crc, bytes.data() + bytes.size() - 4, 4);
    if (codec::crc32(bytes.data(), bytes.size() - 4) != crc)
        throw InputError(name + ": damaged checkpoint (checksum mismatch)");
    const Bytes body(bytes.begin() + sizeof magic, bytes.end() - 4);
    In in(body, name);
    const auto version = in.get<std::uint32_t>();
    if (version != checkpoint_version)
        throw InputError(name + ": checkpoint version " + std::to_string(version) +
                         ", this build reads version " + std::to_string(checkpoint_version));
    if (in.get<std::uint32_t>() != 0x01020304)
        throw InputError(name + ": checkpoint written on a machine of another byte order");

    Checkpoint c;
    in.value(c.scene_hash);
    c.build = in.text();
    SimulationState& s = c.state;
    scalars(in, s);
    particle_columns(in, s.particles);
    const auto walls = in.get<std::uint64_t>();
    if (walls > body.size())
        in.damaged();
    s.walls.resize(walls);
    s.wall_loads.resize(walls);
    for (std::size_t w = 0; w < walls; ++w) {
        s.walls[w].name = in.text();
        wall(in, s.walls[w]);
        const bool servo = in.get<bool>();
        const auto settings = in.get<WallServo>();
        if (servo)
            s.walls[w].servo = settings;
        in.value(s.wall_loads[w]);
    }
    pair_list(in, s.broad_phase.pairs);
    wall_pair_list(in, s.broad_phase.wall_pairs);
    in.column(s.broad_phase.position_at_build);
    in.column(s.broad_phase.wall_point_at_build);
    in.column(s.broad_phase.wall_radius_at_build);
    contact_columns(in, s.pair_contacts);
    contact_columns(in, s.wall_contacts);

    RunProgress& r = c.progress;
    in.value(r.step), in.value(r.particle_steps), in.value(r.series_bytes);
    if (in.get<bool>()) {
        TrajectoryWriterState t;
        in.value(t.bytes);
        in.column(t.frame_index);
        in.column(t.event_index);
        const auto columns = in.get<std::uint64_t>();
        if (columns > body.size())
            in.damaged();
        t.previous.resize(columns);
        for (auto& words : t.previous)
            in.column(words);
        r.trajectory = std::move(t);
    }
    if (!in.done())
        in.damaged();
    return c;
}

} // namespace crumble
