// trajectory.crumble: every column back bit for bit, the lossy mode within
// its recorded bound, random access, a run killed mid-write, and damaged
// files (truncated, bytes flipped) refused with errors naming the frame.

#include "engine/core/errors.hpp"
#include "helpers.hpp"
#include "io/render.hpp"
#include "io/trajectory.hpp"
#include "io/trajectory_codec.hpp"

#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <thread>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace crumble;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

fs::path temp_path(const std::string& name) {
    return fs::temp_directory_path() / ("crumble_traj_" + std::to_string(::getpid()) + "_" + name);
}

FrameFields all_fields() {
    return {true, true, true, true, true, true, true};
}

// A synthetic run: particles drift, some break (the parent leaves, two
// children with new ids arrive), contacts change; awkward doubles included.
std::vector<Frame> synthetic_frames(std::size_t frames, std::size_t n0, const FrameFields& f) {
    std::mt19937_64 rng(7);
    std::normal_distribution<double> jitter(0.0, 1e-6);
    Frame cur;
    for (std::size_t i = 0; i < n0; ++i) {
        cur.id.push_back(i);
        cur.parent.push_back(no_parent);
        cur.generation.push_back(0);
        cur.position.push_back({0.004 * (i % 10), 0.004 * (i / 10 % 10), 0.004 * (i / 100)});
        cur.radius.push_back(0.002);
        cur.velocity.push_back({jitter(rng), -0.0, 1e-310});
        cur.spin.push_back({std::numeric_limits<double>::quiet_NaN(), jitter(rng), 0.0});
        cur.q.push_back(1e6 * (i + 1));
        cur.strength.push_back(2e7 + i);
        for (auto* c : {&cur.stress.xx, &cur.stress.yy, &cur.stress.zz, &cur.stress.xy,
                        &cur.stress.xz, &cur.stress.yz})
            c->push_back(jitter(rng) * 1e12);
    }
    std::uint64_t next_id = n0;
    std::vector<Frame> out;
    for (std::size_t k = 0; k < frames; ++k) {
        for (std::size_t i = 0; i < cur.size(); ++i) {
            cur.position.add(i, {jitter(rng), jitter(rng), -1e-5});
            cur.velocity.x[i] = jitter(rng);
            cur.q[i] *= 1.01;
        }
        if (k % 3 == 2) { // particle k breaks: append its two children, drop it
            const std::size_t i = k % cur.size();
            Frame next;
            for (std::size_t j = 0; j <= cur.size(); ++j) {
                const bool children = j == cur.size();
                for (int c = 0; c < (children ? 2 : (j == i ? 0 : 1)); ++c) {
                    const std::size_t src = children ? i : j;
                    next.id.push_back(children ? next_id++ : cur.id[src]);
                    next.parent.push_back(children ? cur.id[i] : cur.parent[src]);
                    next.generation.push_back(cur.generation[src] + (children ? 1 : 0));
                    next.position.push_back(cur.position.get(src) +
                                            Vec3{children ? 1e-4 * (c ? 1 : -1) : 0, 0, 0});
                    next.radius.push_back(cur.radius[src] / (children ? std::cbrt(2.0) : 1.0));
                    next.velocity.push_back(cur.velocity.get(src));
                    next.spin.push_back(cur.spin.get(src));
                    next.q.push_back(cur.q[src]);
                    next.strength.push_back(cur.strength[src] * (children ? 1.5 : 1.0));
                    for (auto [d, s] : {std::pair{&next.stress.xx, &cur.stress.xx},
                                        {&next.stress.yy, &cur.stress.yy},
                                        {&next.stress.zz, &cur.stress.zz},
                                        {&next.stress.xy, &cur.stress.xy},
                                        {&next.stress.xz, &cur.stress.xz},
                                        {&next.stress.yz, &cur.stress.yz}})
                        d->push_back((*s)[src]);
                }
            }
            cur = std::move(next);
        }
        cur.step = 1000 * k;
        cur.time = 1e-4 * k;
        cur.contacts = {};
        for (std::size_t i = 0; i + 1 < cur.size(); i += 1 + k % 3) {
            cur.contacts.a.push_back(cur.id[i]);
            cur.contacts.b.push_back(cur.id[i + 1]);
            cur.contacts.normal_force.push_back(std::abs(jitter(rng)) * 1e6);
            cur.contacts.tangential_force.push_back({jitter(rng), jitter(rng), jitter(rng)});
        }
        Frame recorded = cur;
        if (!f.lineage)
            recorded.parent.clear(), recorded.generation.clear();
        if (!f.velocity)
            recorded.velocity.clear();
        if (!f.spin)
            recorded.spin.clear();
        if (!f.stress)
            recorded.stress = {};
        if (!f.q)
            recorded.q.clear();
        if (!f.strength)
            recorded.strength.clear();
        if (!f.contacts)
            recorded.contacts = {};
        out.push_back(std::move(recorded));
    }
    return out;
}

std::vector<BreakageEvent> synthetic_events(std::size_t n) {
    std::vector<BreakageEvent> e(n);
    for (std::size_t k = 0; k < n; ++k)
        e[k] = {1e-4 * k,
                k,
                {100 + 2 * k, 101 + 2 * k},
                1e7 + k,
                2e7,
                {0.1 * k, -0.2, 0.3},
                1,
                k % 2 ? BreakageCriterion::max_contact_force : BreakageCriterion::octahedral_shear};
    return e;
}

template <class T> bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

bool same_frame(const Frame& a, const Frame& b) {
    bool same = a.step == b.step && codec::bits(a.time) == codec::bits(b.time) &&
                same_bits(a.id, b.id) && same_bits(a.parent, b.parent) &&
                same_bits(a.generation, b.generation) && same_bits(a.radius, b.radius) &&
                same_bits(a.q, b.q) && same_bits(a.strength, b.strength);
    for (auto [x, y] : {std::pair{&a.position, &b.position},
                        {&a.velocity, &b.velocity},
                        {&a.spin, &b.spin},
                        {&a.contacts.tangential_force, &b.contacts.tangential_force}})
        same = same && same_bits(x->x, y->x) && same_bits(x->y, y->y) && same_bits(x->z, y->z);
    same = same && same_bits(a.stress.xx, b.stress.xx) && same_bits(a.stress.yy, b.stress.yy) &&
           same_bits(a.stress.zz, b.stress.zz) && same_bits(a.stress.xy, b.stress.xy) &&
           same_bits(a.stress.xz, b.stress.xz) && same_bits(a.stress.yz, b.stress.yz);
    return same && same_bits(a.contacts.a, b.contacts.a) && same_bits(a.contacts.b, b.contacts.b) &&
           same_bits(a.contacts.normal_force, b.contacts.normal_force);
}

bool same_event(const BreakageEvent& a, const BreakageEvent& b) {
    return std::memcmp(&a, &b, sizeof a) == 0;
}

void write_trajectory(const fs::path& path, const TrajectoryHeader& h,
                      const std::vector<Frame>& frames, const std::vector<BreakageEvent>& events,
                      bool finish = true) {
    TrajectoryWriter w(path, h);
    for (std::size_t k = 0; k < frames.size(); ++k) {
        w.append_frame(frames[k]);
        if (k < events.size())
            w.append_events({events[k]});
    }
    if (finish)
        w.finish();
}

TrajectoryHeader test_header(const FrameFields& f, std::uint32_t keyframes = 4) {
    TrajectoryHeader h;
    h.scene_text = "[run]\nsteps = 10\n";
    h.scene_source = "synthetic.toml";
    h.seed = 42;
    h.dt = 1e-7;
    h.fields = f;
    h.keyframe_interval = keyframes;
    return h;
}

std::vector<unsigned char> file_bytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}

void put_bytes(const fs::path& p, const std::vector<unsigned char>& b, std::size_t size) {
    std::ofstream(p, std::ios::binary)
        .write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(size));
}

// Reads everything in the file; true when it all matches the original
// (a prefix of its frames and events when the footer was lost).
bool reads_back_as(const fs::path& p, const std::vector<Frame>& frames,
                   const std::vector<BreakageEvent>& events) {
    TrajectoryReader r(p);
    bool ok = r.frames() <= frames.size();
    for (std::size_t k = 0; ok && k < r.frames(); ++k)
        ok = same_frame(r.frame(k), frames[k]);
    const std::vector<BreakageEvent> e = r.events();
    ok = ok && e.size() <= events.size();
    for (std::size_t k = 0; ok && k < e.size(); ++k)
        ok = same_event(e[k], events[k]);
    return ok && (r.recovered() || (r.frames() == frames.size() && e.size() == events.size()));
}

} // namespace

TEST_CASE("every column reads back bit for bit", "[trajectory]") {
    for (const FrameFields f : {all_fields(), FrameFields{}}) {
        const auto path = temp_path("roundtrip.crumble");
        const auto frames = synthetic_frames(23, 150, f);
        const auto events = f.lineage ? synthetic_events(7) : std::vector<BreakageEvent>{};
        write_trajectory(path, test_header(f), frames, events);

        TrajectoryReader r(path);
        CHECK_FALSE(r.recovered());
        CHECK(r.header().fields == f);
        CHECK(r.header().seed == 42);
        CHECK(r.header().scene_text == "[run]\nsteps = 10\n");
        REQUIRE(r.frames() == frames.size());
        for (std::size_t k = 0; k < frames.size(); ++k) {
            INFO("frame " << k);
            CHECK(same_frame(r.frame(k), frames[k]));
        }
        // Random access: out of order, across keyframes.
        for (std::size_t k : {17u, 3u, 22u, 0u, 9u, 8u})
            CHECK(same_frame(r.frame(k), frames[k]));
        const auto back = r.events();
        REQUIRE(back.size() == events.size());
        for (std::size_t k = 0; k < events.size(); ++k)
            CHECK(same_event(back[k], events[k]));
        fs::remove(path);
    }
}

TEST_CASE("lossy positions stay within the bound the header records", "[trajectory]") {
    const auto path = temp_path("lossy.crumble");
    const auto frames = synthetic_frames(12, 200, all_fields());
    TrajectoryHeader h = test_header(all_fields());
    h.position_quantum = 1e-9;
    write_trajectory(path, h, frames, {});
    TrajectoryReader r(path);
    const double bound = codec::header_json(r.header()).at("position_error_bound").get<double>();
    CHECK(bound == 5e-10);
    double worst = 0.0;
    for (std::size_t k = 0; k < frames.size(); ++k) {
        const Frame f = r.frame(k);
        for (std::size_t i = 0; i < f.size(); ++i)
            for (auto [x, y] : {std::pair{&f.position.x, &frames[k].position.x},
                                {&f.position.y, &frames[k].position.y},
                                {&f.position.z, &frames[k].position.z}})
                worst = std::max(worst, std::abs((*x)[i] - (*y)[i]));
        Frame exact = f;
        exact.position = frames[k].position;
        CHECK(same_frame(exact, frames[k])); // everything else is lossless
    }
    CHECK(worst <= bound * (1 + 1e-6));
    CHECK(worst > 0.0);
    fs::remove(path);
}

TEST_CASE("a file without its footer is read by a scan", "[trajectory]") {
    const auto path = temp_path("nofooter.crumble");
    const auto frames = synthetic_frames(9, 80, all_fields());
    const auto events = synthetic_events(5);
    write_trajectory(path, test_header(all_fields()), frames, events, false);
    TrajectoryReader r(path);
    CHECK(r.recovered());
    CHECK(r.tail_bytes() == 0);
    CHECK(reads_back_as(path, frames, events));
    CHECK(r.frames() == frames.size());
    CHECK(r.event_count() == events.size());
    fs::remove(path);
}

TEST_CASE("truncated and damaged files give errors naming the frame, never a crash",
          "[trajectory]") {
    const auto path = temp_path("damage.crumble"), cut = temp_path("damaged.crumble");
    const auto frames = synthetic_frames(8, 20, all_fields());
    const auto events = synthetic_events(4);
    write_trajectory(path, test_header(all_fields(), 3), frames, events);
    const auto bytes = file_bytes(path);

    SECTION("truncated at every length") {
        std::size_t refused = 0, recovered = 0;
        for (std::size_t size = 0; size < bytes.size(); size += 1 + size % 5) {
            put_bytes(cut, bytes, size);
            try {
                INFO("truncated to " << size << " of " << bytes.size() << " bytes");
                const bool same = reads_back_as(cut, frames, events);
                CHECK(same);
                ++recovered;
            } catch (const InputError& e) {
                CHECK_THAT(e.what(), Contains("header"));
                ++refused;
            }
        }
        CHECK(recovered > 0);
        CHECK(refused > 0);
    }
    SECTION("a byte flipped anywhere") {
        std::size_t named = 0;
        for (std::size_t at = 0; at < bytes.size(); at += 1 + at % 3) {
            auto damaged = bytes;
            damaged[at] ^= 0x20;
            put_bytes(cut, damaged, damaged.size());
            try {
                INFO("byte " << at << " flipped");
                const bool same =
                    reads_back_as(cut, frames, events); // the damage hit only the index
                CHECK(same);
            } catch (const InputError& e) {
                const std::string m = e.what();
                const bool names = m.find("frame ") != std::string::npos ||
                                   m.find("header") != std::string::npos ||
                                   m.find("event chunk") != std::string::npos;
                CHECK(names);
                named += m.find("frame ") != std::string::npos;
            }
        }
        CHECK(named > 0);
    }
    SECTION("an unknown frame") {
        TrajectoryReader r(path);
        CHECK_THROWS_WITH(r.frame(8), Contains("frame 8 does not exist"));
    }
    fs::remove(path);
    fs::remove(cut);
}

TEST_CASE("a run killed with SIGKILL mid-write reads back every complete frame", "[trajectory]") {
    const auto dir = temp_path("killed");
    fs::remove_all(dir);
    const std::string scene = std::string(CRUMBLE_SOURCE_DIR) + "/scenes/settle.toml";
    const pid_t child = ::fork();
    REQUIRE(child >= 0);
    if (child == 0) {
        ::execl(CRUMBLE_BINARY, CRUMBLE_BINARY, "run", scene.c_str(), "-o", dir.c_str(),
                "--threads", "1", "--set", "output.every=2e-5", "--set",
                "output.fields=[\"velocity\",\"contacts\"]", nullptr);
        ::_exit(127);
    }
    const auto partial = dir / "trajectory.crumble.partial";
    std::error_code ec;
    for (int t = 0; t < 600 && !(fs::exists(partial, ec) && fs::file_size(partial, ec) > 400000);
         ++t)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ::kill(child, SIGKILL);
    int status = 0;
    ::waitpid(child, &status, 0);
    REQUIRE(WIFSIGNALED(status));
    REQUIRE(fs::exists(partial));

    TrajectoryReader r(partial);
    CHECK(r.recovered());
    REQUIRE(r.frames() > 2);
    std::uint64_t previous_step = 0;
    for (std::size_t k = 0; k < r.frames(); ++k) {
        const Frame f = r.frame(k);
        CHECK(f.size() == 1000);
        CHECK(std::is_sorted(f.id.begin(), f.id.end()));
        CHECK((k == 0 || f.step > previous_step));
        previous_step = f.step;
    }
    fs::remove_all(dir);
}

TEST_CASE("a captured frame is sorted by id and names touching pairs by id", "[trajectory]") {
    using namespace crumble::test;
    const std::string toml =
        "[run]\nsteps = 1\n" + material("sand") +
        "[[lattice]]\nmaterial = \"sand\"\nradius = 0.002\nspacing = 0.00399\ncount = [3, 2, 2]\n";
    auto sim = simulation_from(toml);
    sim->step();
    FrameFields fields;
    fields.velocity = fields.contacts = true;
    const Frame f = capture_frame(*sim, fields);
    CHECK(f.size() == 12);
    CHECK(std::is_sorted(f.id.begin(), f.id.end()));
    CHECK(f.contacts.size() == sim->touching_contacts());
    for (std::size_t c = 0; c < f.contacts.size(); ++c) {
        CHECK(f.contacts.a[c] < f.contacts.b[c]);
        CHECK(f.contacts.normal_force[c] > 0.0);
    }
}

TEST_CASE("the walls and the membrane are recorded with each frame", "[trajectory]") {
    // A column of fixed spheres between two platens, in a membrane under
    // pressure: the membrane's nodes move from step to step.
    WorldDef w;
    MaterialDef sand;
    sand.name = "sand";
    sand.shear_modulus = 28e9;
    sand.poisson = 0.25;
    sand.density = 2650.0;
    MaterialDef rubber = sand;
    rubber.name = "membrane";
    rubber.shear_modulus = 1e9;
    rubber.poisson = 0.5;
    w.materials = {sand, rubber};
    for (int k = 0; k <= 20; ++k) {
        ParticleDef d;
        d.radius = 0.01;
        d.position = {0, 0, 0.002 * k};
        d.fixed = true;
        w.particles.push_back(d);
    }
    w.max_initial_overlap = 3.0;
    WallDef bottom;
    bottom.name = "bottom";
    WallDef top = bottom;
    top.name = "top";
    top.point = {0, 0, 0.04};
    top.normal = {0, 0, -1};
    top.velocity = {0, 0, -0.01};
    w.walls = {bottom, top};
    MembraneDef m;
    m.radius = 0.0105;
    m.top = 0.04;
    m.pressure = 1e6;
    m.node_mass = 1e-5;
    m.material = 1;
    m.bottom_wall = 0;
    m.top_wall = 1;
    w.membrane = m;
    w.dt = 4e-7;
    w.skin = 2e-4;
    Simulation sim(w);

    const auto path = temp_path("boundary.crumble");
    std::vector<Frame> written;
    {
        TrajectoryWriter writer(path, test_header(FrameFields{}));
        for (int k = 0; k < 3; ++k) {
            for (int s = 0; s < 20; ++s)
                sim.step();
            written.push_back(capture_frame(sim, FrameFields{}));
            writer.append_frame(written.back());
        }
        writer.finish();
    }
    REQUIRE(written[0].boundary.recorded);
    const auto same_vec = [](Vec3 a, Vec3 b) {
        return same_bits(std::vector{a.x, a.y, a.z}, std::vector{b.x, b.y, b.z});
    };
    CHECK(written[2].boundary.walls[1].point.z < written[0].boundary.walls[1].point.z);
    CHECK(written[2].boundary.membrane_nodes.x != written[0].boundary.membrane_nodes.x);
    for (const bool scan : {false, true}) {
        if (scan) // without its footer the file is read by a scan, past the BNDY chunks
            fs::resize_file(path, fs::file_size(path) - 1);
        TrajectoryReader r(path);
        REQUIRE(r.frames() == written.size());
        for (std::size_t k = 0; k < written.size(); ++k) {
            INFO("frame " << k << (scan ? ", scanned" : ""));
            const BoundaryFrame got = r.frame(k).boundary, want = written[k].boundary;
            REQUIRE(got.recorded);
            REQUIRE(got.walls.size() == 2);
            for (std::size_t j = 0; j < 2; ++j) {
                CHECK(got.walls[j].kind == WallKind::plane);
                CHECK(same_vec(got.walls[j].point, want.walls[j].point));
                CHECK(same_vec(got.walls[j].normal, want.walls[j].normal));
                CHECK(same_vec(got.walls[j].force, want.walls[j].force));
            }
            CHECK(got.membrane_nodes.x == want.membrane_nodes.x);
            CHECK(got.membrane_nodes.z == want.membrane_nodes.z);
            CHECK(got.membrane_triangles == want.membrane_triangles);
            CHECK(got.membrane_triangles.size() == 3 * sim.membrane()->triangle_count());
        }
    }
    fs::remove(path);

    // A scene with neither walls nor a membrane writes no BNDY chunks.
    auto free = test::simulation_from("[run]\nsteps = 1\n" + test::material("sand") +
                                      "[[particle]]\nmaterial = \"sand\"\nradius = 0.001\n"
                                      "position = [0, 0, 0]\n");
    CHECK_FALSE(capture_frame(*free, FrameFields{}).boundary.recorded);
}

TEST_CASE("a render of one sphere has its silhouette", "[trajectory][render]") {
    Frame f;
    f.id = {0};
    f.position.push_back({0.01, -0.02, 0.03});
    f.radius = {0.002};
    Camera cam;
    cam.width = cam.height = 101;
    const Image img = render(f, cam);
    // The scene's extent is the sphere's box: half its diagonal is r√3.
    const double r_px = 0.5 * 101 / (1.02 * std::sqrt(3.0));
    std::size_t wrong = 0;
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            const double d = std::hypot(x + 0.5 - 50.5, y + 0.5 - 50.5);
            const std::uint8_t* px = &img.rgb[3 * (static_cast<std::size_t>(y) * img.width + x)];
            const bool bg = std::memcmp(px, background, 3) == 0;
            if ((d < r_px - 1 && bg) || (d > r_px + 1 && !bg))
                ++wrong;
        }
    CHECK(wrong == 0);
    // Lit from the upper left: that side is brighter than the lower right.
    const auto lum = [&](int x, int y) { return img.rgb[3 * (y * 101 + x)] + 0; };
    CHECK(lum(40, 40) > lum(62, 62));
}

// The fuzzer's seed corpus (tests/fuzz/corpus): regenerate on purpose only,
// with `crumble_tests "[.corpus]"`.
TEST_CASE("write the fuzzer's seed corpus", "[.corpus]") {
    const fs::path dir = fs::path(CRUMBLE_SOURCE_DIR) / "tests/fuzz/corpus";
    const auto frames = synthetic_frames(5, 6, all_fields());
    write_trajectory(dir / "all-fields.crumble", test_header(all_fields(), 2), frames,
                     synthetic_events(3));
    write_trajectory(dir / "no-footer.crumble", test_header(all_fields(), 2), frames,
                     synthetic_events(2), false);
    TrajectoryHeader lossy = test_header(FrameFields{});
    lossy.position_quantum = 1e-9;
    write_trajectory(dir / "lossy-minimal.crumble", lossy, synthetic_frames(4, 5, FrameFields{}),
                     {});
}
