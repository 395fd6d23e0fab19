// The regression guard: three short scenes (a crushing lattice under a servo
// platen, a frictional lattice of grains thrown about under gravity, a small
// triaxial test in its membrane), each run at 1, 2, 3, 5 and 8 threads,
// must give one state hash at every thread count, and the hash pinned for
// this build in tests/golden/state_hashes.txt (after Box2D's determinism
// test). A change that moves any bit of any of them fails here; one meant to
// (new physics, a reordered sum) records the new hashes:
//
//   CRUMBLE_GOLDEN_RECORD=1 build/tests/crumble_tests '[golden]'
//
// and says why in its commit. Bits differ between instruction sets (fused
// multiply-adds under -march=native), compilers and optimisation levels, so a
// hash is pinned per build: the compiler, the build type and the instruction
// set xsimd targets.

#include "engine/protocols/triaxial.hpp"
#include "helpers.hpp"

#include <catch2/catch.hpp>
#include <tbb/global_control.h>
#include <xsimd/xsimd.hpp>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

using namespace crumble;
using namespace crumble::test;

namespace {

// FNV-1a over the bytes of everything a step changes.
struct StateHash {
    std::uint64_t h = 1469598103934665603ull;
    void bytes(const void* p, std::size_t n) {
        const auto* b = static_cast<const unsigned char*>(p);
        for (std::size_t k = 0; k < n; ++k)
            h = (h ^ b[k]) * 1099511628211ull;
    }
    template <class T> void column(const std::vector<T>& v) {
        bytes(v.data(), v.size() * sizeof(T));
    }
    void column(const Vec3Column& v) { column(v.x), column(v.y), column(v.z); }
    template <class T> void value(const T& v) { bytes(&v, sizeof(T)); }

    void simulation(const Simulation& sim) {
        const Particles& p = sim.particles();
        value(sim.steps()), value(sim.time()), value(sim.breakages());
        column(p.id), column(p.position), column(p.velocity), column(p.radius);
        if (p.has_spin())
            column(p.spin);
        // The springs over the Verlet list, as a run that evaluates every
        // candidate holds them: a pair the contact list leaves out has none.
        const BroadPhase& b = sim.broad_phase();
        Vec3Column shear = sim.pair_contacts().shear;
        if (b.pruning()) {
            shear = Vec3Column{};
            shear.resize(b.candidates().size());
            for (std::size_t k = 0; k < b.pairs().size(); ++k)
                shear.set(b.candidate_of()[k], sim.pair_contacts().shear.get(k));
        }
        column(shear);
        for (const WallDef& w : sim.walls())
            value(w.point), value(w.velocity), value(w.radius);
        if (const Membrane* m = sim.membrane())
            value(m->volume());
    }
};

// A loose lattice of grains thrown about at random, colliding at once.
std::string settling_packing() {
    return "[run]\nduration = 1.0\nseed = 7\ngravity = [0.0, 0.0, -9.81]\n" +
           material("sand", "viscous", 0.3, 0.5) +
           "[[lattice]]\nmaterial = \"sand\"\nradius = 0.0015\norigin = [0.0015, 0.0015, "
           "0.0015]\nspacing = 0.00302\ncount = [8, 8, 6]\nrandom_speed = 0.5\n"
           "[[wall]]\nname = \"floor\"\nkind = \"plane\"\nmaterial = \"sand\"\n"
           "normal = [0.0, 0.0, 1.0]\n";
}

// 100 grains of 4 mm at e0 = 0.75 in a cell twice as high as it is wide.
std::string small_triaxial() {
    return "[run]\nseed = 5\n" + material("sand", "local", 0.5, 0.5) +
           "[breakage]\nq0 = 5e6\nrelax_steps = 100\n"
           "[triaxial]\ngrains = 100\ngrain_diameter = 0.004\nheight = 0.031034\n"
           "diameter = 0.015517\nvoid_ratio = 0.75\nboundary = \"membrane\"\n"
           "confining_pressure = 1e6\naxial_strain_max = 0.002\nincrement_steps = 20\n"
           "expansion_steps = 2000\nsettle_steps = 100\ncompression_friction = 0.2\n";
}

std::uint64_t run_scene(const std::string& name, int threads) {
    tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism,
                                    static_cast<std::size_t>(threads));
    StateHash hash;
    if (name == "small_triaxial") {
        const Scene s = parse_scene(small_triaxial(), "golden.toml", ".");
        TriaxialCallbacks cb;
        cb.on_step = [](const Simulation&) {};
        cb.on_stage = [](const std::string&, const std::string&) {};
        cb.on_row = [&](const TriaxialRow& row, Simulation& sim) {
            hash.value(row);
            hash.simulation(sim);
        };
        run_triaxial(s.world, *s.triaxial, cb);
        return hash.h;
    }
    const bool lattice = name == "crushing_lattice";
    auto sim = simulation_from(lattice ? crushing_lattice() : settling_packing());
    for (int s = 0; s < (lattice ? 600 : 3000); ++s)
        sim->step();
    if (lattice)
        REQUIRE(sim->breakages() > 0);
    else
        REQUIRE(sim->touching_contacts() > 0);
    hash.simulation(*sim);
    return hash.h;
}

std::string build_key() {
#if defined(__clang__)
    const std::string compiler = "clang-" + std::to_string(__clang_major__);
#elif defined(__GNUC__)
    const std::string compiler = "gcc-" + std::to_string(__GNUC__);
#else
    const std::string compiler = "unknown";
#endif
    return compiler + "/" + CRUMBLE_BUILD_TYPE + "/" + xsimd::default_arch::name();
}

const char* golden_file = CRUMBLE_SOURCE_DIR "/tests/golden/state_hashes.txt";

// "scene build hash" per line; '#' starts a comment.
std::map<std::string, std::string> read_golden() {
    std::map<std::string, std::string> pinned;
    std::ifstream in(golden_file);
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#')
            continue;
        std::istringstream words(line);
        std::string scene, build, hash;
        if (words >> scene >> build >> hash)
            pinned[scene + " " + build] = hash;
    }
    return pinned;
}

std::string hex(std::uint64_t h) {
    std::ostringstream s;
    s << std::hex << std::setw(16) << std::setfill('0') << h;
    return s.str();
}

} // namespace

TEST_CASE("Golden: three short scenes give their pinned state hash at 1, 2, 3, 5 and 8 threads",
          "[golden]") {
    const std::string build = build_key();
    const bool record = std::getenv("CRUMBLE_GOLDEN_RECORD") != nullptr;
    std::map<std::string, std::string> pinned = read_golden();
    for (const std::string scene : {"crushing_lattice", "settling_packing", "small_triaxial"}) {
        INFO("scene " << scene << ", build " << build);
        const std::uint64_t one = run_scene(scene, 1);
        for (int threads : {2, 3, 5, 8}) {
            INFO(threads << " threads");
            CHECK(hex(run_scene(scene, threads)) == hex(one));
        }
        const std::string key = scene + " " + build;
        if (record) {
            pinned[key] = hex(one);
            continue;
        }
        INFO("no hash pinned for this build in tests/golden/state_hashes.txt: record one with "
             "CRUMBLE_GOLDEN_RECORD=1 build/tests/crumble_tests '[golden]'");
        REQUIRE(pinned.count(key) == 1);
        CHECK(pinned[key] == hex(one));
    }
    if (record) {
        std::ofstream out(golden_file);
        out << "# State hashes of tests/golden_test.cpp's scenes: scene, build "
               "(compiler/build type/instruction set), FNV-1a hash.\n";
        for (const auto& [key, hash] : pinned)
            out << key << " " << hash << "\n";
    }
}
