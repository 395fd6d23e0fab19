// Broad phase: the Verlet list holds every pair it must, springs survive
// rebuilds, and the trajectory does not depend on the thread count.

#include "helpers.hpp"

#include <catch2/catch.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstring>
#include <set>

using namespace crumble;
using namespace crumble::test;

namespace {

// A frictional block of grains on a floor inside a cylinder, sheared by a
// top platen that slides and sinks: lasting contacts with springs, and with
// a small skin, rebuilds by displacement every few tens of steps.
std::string sheared_block() {
    return "[run]\nduration = 1.0\ngravity = [0.0, 0.0, -9.81]\nseed = 3\n"
           "[neighbor]\nskin = 2e-5\n" +
           material("sand", "viscous", 0.5, 0.5) +
           "[[lattice]]\nmaterial = \"sand\"\nradius = 0.002\norigin = [0.007, 0.007, 0.002]\n"
           "spacing = 0.004\ncount = [5, 5, 4]\nrandom_speed = 0.02\n"
           "[[wall]]\nkind = \"plane\"\nmaterial = \"sand\"\nnormal = [0.0, 0.0, 1.0]\n"
           "[[wall]]\nkind = \"plane\"\nmaterial = \"sand\"\npoint = [0.0, 0.0, 0.015995]\n"
           "normal = [0.0, 0.0, -1.0]\nvelocity = [0.5, 0.0, -0.01]\n"
           "[[wall]]\nkind = \"cylinder\"\nmaterial = \"sand\"\npoint = [0.015, 0.015, 0.0]\n"
           "radius = 0.0213\nheight = 0.05\n";
}

// A bit-level fingerprint of positions, velocities and spins.
std::uint64_t state_hash(const Particles& p) {
    std::uint64_t h = 1469598103934665603ULL;
    const auto mix = [&](double v) {
        std::uint64_t bits;
        std::memcpy(&bits, &v, sizeof bits);
        h = (h ^ bits) * 1099511628211ULL;
    };
    for (std::size_t i = 0; i < p.size(); ++i) {
        mix(p.position.x[i]), mix(p.position.y[i]), mix(p.position.z[i]);
        mix(p.velocity.x[i]), mix(p.velocity.y[i]), mix(p.velocity.z[i]);
        if (p.has_spin())
            mix(p.spin.x[i]), mix(p.spin.y[i]), mix(p.spin.z[i]);
    }
    return h;
}

} // namespace

TEST_CASE("The neighbour list holds exactly the pairs within the cutoff", "[broad_phase]") {
    auto sim = simulation_from(sheared_block());
    for (int s = 0; s < 1500; ++s)
        sim->step();
    REQUIRE(sim->broad_phase().rebuilds() > 1);
    const Particles& p = sim->particles();
    const PairList& list = sim->broad_phase().pairs();
    std::set<std::pair<std::uint32_t, std::uint32_t>> listed;
    for (std::size_t k = 0; k < list.size(); ++k)
        listed.insert({list.first[k], list.partner[k]});
    // Every touching pair is listed (brute force over all pairs).
    std::size_t touching = 0;
    for (std::uint32_t i = 0; i < p.size(); ++i)
        for (std::uint32_t j = i + 1; j < p.size(); ++j)
            if (norm(p.position.get(i) - p.position.get(j)) < p.radius[i] + p.radius[j]) {
                ++touching;
                CHECK(listed.count({i, j}) == 1);
            }
    CHECK(touching > 50);
}

TEST_CASE("Tangential springs survive neighbour rebuilds", "[broad_phase]") {
    // Same scene, rebuilt only when needed and rebuilt every step: the same bits.
    // The storage stays in one order: re-sorting at different rebuilds would
    // sum each particle's forces in another order (same physics, other bits).
    auto normal = simulation_from(sheared_block(), {"neighbor.sort=none"});
    auto forced =
        simulation_from(sheared_block(), {"neighbor.rebuild_every=1", "neighbor.sort=none"});
    for (int s = 0; s < 2000; ++s) {
        normal->step();
        forced->step();
    }
    CHECK(forced->broad_phase().rebuilds() == 2001);
    CHECK(normal->broad_phase().rebuilds() > 10);
    CHECK(normal->broad_phase().rebuilds() < 200);
    // Springs were carried (a lost spring would change the trajectory).
    double stored = 0.0;
    for (double s : normal->pair_contacts().shear.x)
        stored += std::abs(s);
    CHECK(stored > 0.0);
    CHECK(state_hash(normal->particles()) == state_hash(forced->particles()));
}

TEST_CASE("One and two threads give bit-identical trajectories", "[broad_phase][determinism]") {
    std::uint64_t hashes[2];
    for (int t = 1; t <= 2; ++t) {
        tbb::global_control threads(tbb::global_control::max_allowed_parallelism, t);
        auto sim = simulation_from(sheared_block());
        for (int s = 0; s < 2000; ++s)
            sim->step();
        hashes[t - 1] = state_hash(sim->particles());
    }
    CHECK(hashes[0] == hashes[1]);
}

TEST_CASE("Morton re-sorting moves storage, not particles", "[broad_phase][morton]") {
    auto sorted = simulation_from(sheared_block());
    auto plain = simulation_from(sheared_block(), {"neighbor.sort=none"});
    for (int s = 0; s < 600; ++s) {
        sorted->step();
        plain->step();
    }
    REQUIRE(sorted->spatial_sorts() > 0);
    REQUIRE(plain->spatial_sorts() == 0);
    const Particles& a = sorted->particles();
    const Particles& b = plain->particles();
    CHECK(!std::is_sorted(a.id.begin(), a.id.end())); // the storage was reordered
    // Each particle, found by id, is where it is without sorting: only the
    // order of each force sum differs (last-bit rounding, grown over 600 steps).
    std::vector<std::size_t> where(b.size());
    for (std::size_t i = 0; i < a.size(); ++i)
        where[a.id[i]] = i;
    for (std::size_t i = 0; i < b.size(); ++i) {
        const std::size_t k = where[b.id[i]];
        CHECK(norm(a.position.get(k) - b.position.get(i)) < 1e-12);
        CHECK(a.radius[k] == b.radius[i]);
    }
    // Springs were carried across the reordering: the same total stored.
    double springs_sorted = 0.0, springs_plain = 0.0;
    for (std::size_t k = 0; k < sorted->pair_contacts().size(); ++k)
        springs_sorted += norm(sorted->pair_contacts().shear.get(k));
    for (std::size_t k = 0; k < plain->pair_contacts().size(); ++k)
        springs_plain += norm(plain->pair_contacts().shear.get(k));
    CHECK(springs_sorted > 0.0);
    CHECK(std::abs(springs_sorted - springs_plain) < 1e-9 * springs_plain);
}
