// Broad phase: the Verlet list holds every pair it must (both grids, against
// brute force, at size ratios to 1000), the contact list pruned from it every
// pair within its margin, springs survive rebuilds and prunings, and the
// trajectory depends neither on the thread count, nor on the grid, nor on
// the contact margin.

#include "engine/core/random.hpp"
#include "engine/protocols/packing.hpp"
#include "helpers.hpp"

#include <catch2/catch.hpp>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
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

// A polydisperse packing (ratio 10) colliding in a box: many rebuilds,
// springs carried through collisions.
std::string colliding_packing() {
    return "[run]\nduration = 1.0\nseed = 4\n" + material("sand", "viscous", 0.5, 0.5) +
           "[[random_packing]]\nmaterial = \"sand\"\ncount = 380\nradius_min = 2e-4\n"
           "radius_max = 2e-3\nsize_distribution = \"power_law\"\nfractal_dimension = 1.0\n"
           "region = \"box\"\nbox_min = [0.0, 0.0, 0.0]\nbox_max = [0.012, 0.012, 0.012]\n"
           "random_speed = 3.0\n"
           "[[wall]]\nkind = \"plane\"\nmaterial = \"sand\"\nnormal = [0.0, 0.0, 1.0]\n"
           "[[wall]]\nkind = \"plane\"\nmaterial = \"sand\"\npoint = [0.0, 0.0, 0.012]\n"
           "normal = [0.0, 0.0, -1.0]\n";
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

namespace {

// Particles of a power-law size distribution (N(> r) ~ 1/r) at random
// positions in a cube, overlaps allowed, at a solid fraction of 0.5; the
// first two have the largest and the smallest radius, so the drawn ratio is
// the one asked for. Every size meets every size, and pairs cross cells of
// every level.
Particles polydisperse_cloud(std::size_t n, double ratio, std::uint64_t seed) {
    const double r_max = 0.002, r_min = r_max / ratio;
    Particles p;
    double solid = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const double u = i == 0   ? 1.0
                         : i == 1 ? 0.0
                                  : random_uniform(seed, RandomStream::packing_radius, i, 0);
        const double r = ratio == 1.0 ? r_max : power_law_radius(r_min, r_max, 1.0, u);
        p.radius.push_back(r);
        solid += 4.0 / 3.0 * std::numbers::pi * r * r * r;
    }
    const double side = std::cbrt(solid / 0.5);
    for (std::size_t i = 0; i < n; ++i) {
        const auto u = [&](std::uint64_t k) {
            return random_uniform(seed, RandomStream::packing_position, i, k);
        };
        p.position.push_back({side * u(0), side * u(1), side * u(2)});
        p.id.push_back(i);
    }
    return p;
}

using PairSet = std::set<std::pair<std::uint32_t, std::uint32_t>>;

PairSet within_cutoff_brute_force(const Particles& p, double skin) {
    PairSet pairs;
    for (std::uint32_t i = 0; i < p.size(); ++i)
        for (std::uint32_t j = i + 1; j < p.size(); ++j) {
            const double dx = p.position.x[i] - p.position.x[j],
                         dy = p.position.y[i] - p.position.y[j],
                         dz = p.position.z[i] - p.position.z[j];
            const double cut = p.radius[i] + p.radius[j] + skin;
            if (dx * dx + dy * dy + dz * dz < cut * cut)
                pairs.insert({i, j});
        }
    return pairs;
}

PairList list_of(const Particles& p, double skin, GridKind grid) {
    BroadPhase bp(BroadPhaseSettings{skin, 0, grid});
    PairContacts pair_contacts;
    ContactColumns wall_contacts;
    bp.rebuild(p, {}, pair_contacts, wall_contacts);
    return bp.pairs();
}

} // namespace

TEST_CASE("Both grids list exactly the brute-force pairs at size ratios 1 to 1000",
          "[broad_phase]") {
    const double ratio = GENERATE(1.0, 4.0, 16.0, 64.0, 400.0, 1000.0);
    const Particles p = polydisperse_cloud(2000, ratio, 11);
    double r_min = INFINITY, r_max = 0.0;
    for (double r : p.radius)
        r_min = std::min(r_min, r), r_max = std::max(r_max, r);
    const double skin = 0.2 * r_min;
    const PairSet expected = within_cutoff_brute_force(p, skin);
    // Pairs across most of the range: a large particle and one of the smallest.
    std::size_t wide = 0;
    for (auto [i, j] : expected)
        wide += std::max(p.radius[i], p.radius[j]) > 0.25 * r_max &&
                std::min(p.radius[i], p.radius[j]) < 4.0 * r_min;
    INFO("size ratio " << ratio << ", drawn " << r_max / r_min << ", " << expected.size()
                       << " pairs, " << wide << " of them wide");
    CHECK(r_max / r_min == Approx(ratio));
    CHECK(expected.size() > p.size() / 4);
    if (ratio > 1.0)
        CHECK(wide > 0);
    for (GridKind grid : {GridKind::single, GridKind::hierarchical}) {
        const PairList list = list_of(p, skin, grid);
        PairSet listed;
        for (std::size_t k = 0; k < list.size(); ++k) {
            // Rows over the first particle, partners above it and ascending.
            CHECK(list.first[k] < list.partner[k]);
            if (k > 0 && list.first[k] == list.first[k - 1])
                CHECK(list.partner[k - 1] < list.partner[k]);
            listed.insert({list.first[k], list.partner[k]});
        }
        CHECK(list.size() == listed.size());
        CHECK(listed == expected);
    }
}

TEST_CASE("The hierarchical grid puts each particle in the level of its cutoff", "[broad_phase]") {
    const Particles p = polydisperse_cloud(2000, 400.0, 5);
    const double skin = 1e-6;
    BroadPhase bp(BroadPhaseSettings{skin, 0, GridKind::hierarchical});
    PairContacts pair_contacts;
    ContactColumns wall_contacts;
    bp.rebuild(p, {}, pair_contacts, wall_contacts);
    // Level h has cells (2 r_min + skin) 2^h wide and holds the cutoffs 2r + skin
    // above half that.
    const double r_min = *std::min_element(p.radius.begin(), p.radius.end());
    std::set<long> levels;
    for (double r : p.radius)
        levels.insert(std::lround(std::ceil(std::log2((2.0 * r + skin) / (2.0 * r_min + skin)))));
    CHECK(levels.size() >= 6);
    CHECK(bp.levels_used() == levels.size());
}

TEST_CASE("Both grids find the pairs of clusters far apart (cells widened to fit the keys)",
          "[broad_phase]") {
    Particles p = polydisperse_cloud(300, 16.0, 2);
    const std::size_t n = p.size();
    for (std::size_t i = 0; i < n; ++i) {
        p.position.push_back(p.position.get(i) + Vec3{5000.0, 0.0, 3000.0});
        p.radius.push_back(p.radius[i]);
        p.id.push_back(n + i);
    }
    const PairSet expected = within_cutoff_brute_force(p, 1e-5);
    for (GridKind grid : {GridKind::single, GridKind::hierarchical}) {
        const PairList list = list_of(p, 1e-5, grid);
        PairSet listed;
        for (std::size_t k = 0; k < list.size(); ++k)
            listed.insert({list.first[k], list.partner[k]});
        CHECK(listed == expected);
    }
}

TEST_CASE("The contact list holds exactly the Verlet pairs within its margin at its pruning",
          "[broad_phase]") {
    auto sim = simulation_from(colliding_packing(),
                               {"neighbor.skin=2e-4", "neighbor.contact_margin=2e-5"});
    for (int s = 0; s < 1500; ++s)
        sim->step();
    const BroadPhase& b = sim->broad_phase();
    REQUIRE(b.pruning());
    REQUIRE(b.prunes() > 5);
    const BroadPhaseState state = b.state();
    const PairList &list = b.pairs(), &candidates = b.candidates();
    REQUIRE(b.candidate_of().size() == list.size());
    REQUIRE(list.size() < candidates.size());
    std::set<std::uint32_t> kept;
    for (std::size_t k = 0; k < list.size(); ++k) {
        const std::uint32_t c = b.candidate_of()[k];
        CHECK(list.first[k] == candidates.first[c]);
        CHECK(list.partner[k] == candidates.partner[c]);
        if (k > 0)
            CHECK(c > b.candidate_of()[k - 1]); // in the Verlet list's order
        kept.insert(c);
    }
    const Particles& p = sim->particles();
    const auto at_prune = [&](std::uint32_t i) { return state.position_at_prune.get(i); };
    std::size_t within = 0;
    for (std::uint32_t c = 0; c < candidates.size(); ++c) {
        const std::uint32_t i = candidates.first[c], j = candidates.partner[c];
        const double gap = norm(at_prune(i) - at_prune(j)) - p.radius[i] - p.radius[j];
        within += gap < 2e-5;
        CHECK((gap < 2e-5) == (kept.count(c) == 1));
    }
    CHECK(within == list.size());
    // The transpose lists each pair under its partner.
    for (std::uint32_t j = 0; j < p.size(); ++j)
        for (std::uint32_t r = list.reverse_offset[j]; r < list.reverse_offset[j + 1]; ++r)
            CHECK(list.partner[list.reverse_pair[r]] == j);
    CHECK(list.reverse_pair.size() == list.size());
}

TEST_CASE("The contact margin leaves the trajectory's bits as they are",
          "[broad_phase][determinism]") {
    // Without a contact list, with one pruned every few steps, and with one
    // pruned most steps: a pair left out touches no partner, so its spring
    // and its load are zero and every sum adds the same terms in one order.
    auto whole = simulation_from(sheared_block(), {"neighbor.contact_margin=0"});
    auto pruned = simulation_from(sheared_block(), {"neighbor.contact_margin=5e-6"});
    auto tight = simulation_from(sheared_block(), {"neighbor.contact_margin=1e-7"});
    for (int s = 0; s < 2000; ++s)
        whole->step(), pruned->step(), tight->step();
    CHECK_FALSE(whole->broad_phase().pruning());
    CHECK(pruned->broad_phase().prunes() > 20);
    CHECK(tight->broad_phase().prunes() > 1000);
    CHECK(pruned->broad_phase().pairs().size() < whole->broad_phase().pairs().size());
    CHECK(whole->touching_contacts() > 50);
    CHECK(state_hash(pruned->particles()) == state_hash(whole->particles()));
    CHECK(state_hash(tight->particles()) == state_hash(whole->particles()));
    CHECK(pruned->broad_phase().rebuilds() == whole->broad_phase().rebuilds());
}

TEST_CASE("Single and hierarchical grids give bit-identical trajectories",
          "[broad_phase][determinism]") {
    const std::string scene = colliding_packing();
    auto single = simulation_from(scene, {"neighbor.grid=single"});
    auto hierarchical = simulation_from(scene, {"neighbor.grid=hierarchical"});
    std::size_t most_touching = 0;
    for (int s = 0; s < 4000; ++s) {
        single->step();
        hierarchical->step();
        most_touching = std::max(most_touching, hierarchical->touching_contacts());
    }
    CHECK(hierarchical->broad_phase().rebuilds() > 10);
    CHECK(most_touching > 5);
    CHECK(hierarchical->broad_phase().pairs().partner == single->broad_phase().pairs().partner);
    CHECK(state_hash(single->particles()) == state_hash(hierarchical->particles()));
}

TEST_CASE("The power-law radii follow N(> r) ~ r^-D between their bounds", "[packing]") {
    const double r_min = 1e-5, r_max = 4e-3, dimension = 2.5;
    CHECK(power_law_radius(r_min, r_max, dimension, 0.0) == Approx(r_min));
    CHECK(power_law_radius(r_min, r_max, dimension, 1.0) == Approx(r_max));
    // The fraction above r is ((r/r_min)^-D - tail) / (1 - tail), tail = (r_max/r_min)^-D.
    const double tail = std::pow(r_max / r_min, -dimension);
    for (double r : {2e-5, 1e-4, 1e-3}) {
        const double above = (std::pow(r / r_min, -dimension) - tail) / (1.0 - tail);
        CHECK(power_law_radius(r_min, r_max, dimension, 1.0 - above) == Approx(r).epsilon(1e-9));
    }
}

TEST_CASE("The hierarchical grid lists the same pairs at one and two threads",
          "[broad_phase][determinism]") {
    // Ten levels, the finest hashed, in blocks that two threads share.
    const Particles p = polydisperse_cloud(5000, 400.0, 9);
    const double skin = 0.2 * 0.002 / 400.0;
    PairList lists[2];
    for (int t = 1; t <= 2; ++t) {
        tbb::global_control threads(tbb::global_control::max_allowed_parallelism, t);
        lists[t - 1] = list_of(p, skin, GridKind::hierarchical);
    }
    CHECK(lists[0].size() > 1000);
    CHECK(lists[0].offset == lists[1].offset);
    CHECK(lists[0].partner == lists[1].partner);
    CHECK(lists[0].reverse_pair == lists[1].reverse_pair);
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
