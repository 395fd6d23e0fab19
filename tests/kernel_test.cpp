// The SIMD pair kernel against its scalar reference (the same template run
// one pair at a time) on random pairs and on the edge cases of the law.
//
// Tolerance: each value within 1e-12 of the largest magnitude of its column.
// engine/core/forces.cpp is compiled with -ffp-contract=off so that no multiply-
// add is fused in one path and not in the other; the Release build then
// gives the same bits in both (checked when this test was written), the
// sanitizer build (RelWithDebInfo) differs in the last bits. (With
// contraction on, a contact right on the Coulomb limit slid in one path
// and stuck in the other: differences of 1e-6 N, far outside this bound.)

#include "engine/core/broad_phase.hpp"
#include "engine/core/forces.hpp"
#include "engine/core/integrator.hpp"
#include "engine/core/materials.hpp"
#include "engine/core/stress.hpp"
#include "kernels/lanes.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>

using namespace crumble;

namespace {

MaterialTable table(int materials) {
    std::vector<MaterialDef> defs;
    for (int m = 0; m < materials; ++m) {
        MaterialDef d;
        d.name = "m" + std::to_string(m);
        d.shear_modulus = 28e9 / (1 + m);
        d.poisson = 0.25 + 0.05 * m;
        d.density = 2650.0;
        d.friction = 0.5 - 0.1 * m;
        d.damping = Damping::viscous;
        d.restitution = 0.5 + 0.1 * m;
        defs.push_back(d);
    }
    return MaterialTable(defs, {});
}

// Particles in pairs (2k, 2k+1) plus random extra pairs, with every column
// the pair kernel reads.
struct Case {
    Particles p;
    PairList pairs;
    PairContacts contacts;
};

void add_particle(Particles& p, Vec3 x, double r, std::mt19937_64& rng, std::uint32_t material) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double mass = 2650.0 * 4.0 / 3.0 * 3.14159265358979 * r * r * r;
    p.position.push_back(x);
    p.velocity.push_back({0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng)});
    p.force.push_back({1e-2 * u(rng), 1e-2 * u(rng), 1e-2 * u(rng)});
    p.spin.push_back({50 * u(rng), 50 * u(rng), 50 * u(rng)});
    p.torque.push_back({1e-5 * u(rng), 1e-5 * u(rng), 1e-5 * u(rng)});
    p.radius.push_back(r);
    p.mass.push_back(mass);
    p.inv_mass.push_back(1.0 / mass);
    p.inv_inertia.push_back(1.0 / (0.4 * mass * r * r));
    p.material.push_back(material);
    p.id.push_back(p.id.size());
}

// Pair kinds, each a distance and a spring that exercise one part of the law.
enum class Kind {
    random,
    exactly_touching,
    zero_overlap_gap,
    coincident,
    sliding,
    opened,
    born,
    closed
};

Case make_case(std::uint64_t seed, int materials, bool birth_overlap) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
    Case c;
    std::vector<Kind> kinds;
    const Kind all[] = {Kind::random,
                        Kind::exactly_touching,
                        Kind::zero_overlap_gap,
                        Kind::coincident,
                        Kind::sliding,
                        Kind::opened,
                        Kind::born,
                        Kind::closed};
    for (int k = 0; k < 203; ++k) // not a multiple of any batch width: the tail runs too
        kinds.push_back(k < 8 ? all[k] : (u01(rng) < 0.6 ? Kind::random : all[k % 8]));
    std::shuffle(kinds.begin() + 8, kinds.end(), rng);

    std::vector<Vec3> springs;
    std::vector<double> births;
    for (Kind kind : kinds) {
        const double ri = 0.002 * (0.25 + u01(rng)), rj = 0.002 * (0.25 + u01(rng));
        Vec3 dir{u(rng), u(rng), u(rng)};
        dir = (1.0 / norm(dir)) * dir;
        const double reach = ri + rj;
        double dist = reach * (1.0 - 2e-3 * u(rng)); // touching or just apart
        Vec3 spring{1e-7 * u(rng), 1e-7 * u(rng), 1e-7 * u(rng)};
        double birth = 0.0;
        switch (kind) {
        case Kind::random:
            break;
        case Kind::exactly_touching:
            dist = reach, spring = {};
            break;
        case Kind::zero_overlap_gap:
            dist = reach * (1.0 + 1e-3);
            break;
        case Kind::coincident:
            dist = 0.0;
            break;
        // A spring far past the Coulomb limit of a light overlap: gross sliding.
        case Kind::sliding:
            dist = reach * (1.0 - 1e-5), spring = {1e-4, -2e-4, 1e-4};
            break;
        // A contact that carried a spring and opened during the step: forgotten.
        case Kind::opened:
            dist = reach * (1.0 + 1e-6);
            break;
        // Fragments born overlapping: part of the overlap is inert.
        case Kind::born:
            dist = reach * (1.0 - 1e-3), birth = birth_overlap ? reach * 5e-4 : 0.0;
            break;
        // A contact that closed during the step: no spring yet, a first force.
        case Kind::closed:
            dist = reach * (1.0 - 1e-6), spring = {};
            break;
        }
        Vec3 xi{0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng)};
        if (kind == Kind::exactly_touching)
            xi = {}, dir = {1.0, 0.0, 0.0}; // the centre distance is R_i + R_j to the bit
        const std::uint32_t mi = static_cast<std::uint32_t>(rng() % materials);
        const std::uint32_t mj = static_cast<std::uint32_t>(rng() % materials);
        add_particle(c.p, xi, ri, rng, mi);
        add_particle(c.p, xi - dist * dir, rj, rng, mj);
        springs.push_back(spring);
        births.push_back(birth);
    }
    const std::size_t n = c.p.size();
    c.pairs.offset.assign(n + 1, 0);
    for (std::uint32_t i = 0; i < n; i += 2) {
        c.pairs.first.push_back(i);
        c.pairs.partner.push_back(i + 1);
        c.pairs.offset[i + 1] = c.pairs.offset[i] + 1;
        c.pairs.offset[i + 2] = c.pairs.offset[i + 1];
    }
    c.contacts.tracks_birth_overlap = birth_overlap;
    c.contacts.resize(c.pairs.size());
    for (std::size_t k = 0; k < springs.size(); ++k) {
        c.contacts.shear.set(k, springs[k]);
        if (birth_overlap)
            c.contacts.birth_overlap[k] = births[k];
    }
    return c;
}

// Within 1e-12 of the column's largest value, and, for a column stored as
// float (`rounding` 2^-24), besides one rounding of the value itself: the
// two kernels' doubles may fall either side of a float's rounding boundary.
void check_column(const std::vector<double>& simd, const std::vector<double>& scalar,
                  const char* what, double rounding = 0.0) {
    double scale = 0.0;
    for (double v : scalar)
        scale = std::max(scale, std::abs(v));
    INFO(what);
    for (std::size_t k = 0; k < simd.size(); ++k) {
        INFO("pair " << k << ": " << simd[k] << " against " << scalar[k]);
        REQUIRE(std::isfinite(simd[k]));
        CHECK(std::abs(simd[k] - scalar[k]) <=
              1e-12 * scale + 2.0 * rounding * std::abs(scalar[k]));
    }
}

// One field of every pair's load line.
std::vector<double> load_field(const PairContacts& c, PairContacts::Load::Field f) {
    std::vector<double> v(c.size());
    for (std::size_t k = 0; k < c.size(); ++k)
        v[k] = c.load(k)[f];
    return v;
}

void compare(const Case& c, const MaterialTable& m, double dt, double& sliding_seen) {
    PairContacts simd = c.contacts, scalar = c.contacts;
    PairPacking simd_packing, scalar_packing;
    compute_pair_forces(ParticleBlocks{}, c.p, m, c.pairs, simd, simd_packing, dt,
                        ForceKernel::simd);
    compute_pair_forces(ParticleBlocks{}, c.p, m, c.pairs, scalar, scalar_packing, dt,
                        ForceKernel::scalar);
    using Load = PairContacts::Load;
    for (const PairContacts* pc : {&simd, &scalar}) {
        REQUIRE(pc->loads.size() == c.pairs.size() * Load::stride);
        for (std::size_t k = 0; k < c.pairs.size(); ++k) {
            INFO("pair " << k);
            const double elastic = pc->elastic_overlap(k);
            CHECK(elastic >= 0.0);
            CHECK(elastic <= pc->overlap(k));
            if (!c.contacts.tracks_birth_overlap)
                CHECK(elastic == pc->overlap(k));
            if (pc->overlap(k) > 0.0) // a float's three components
                CHECK(norm(pc->normal(k)) == Approx(1.0).epsilon(3e-7));
            else // open: nothing to hand over
                CHECK((norm(pc->force(k)) == 0.0 && norm(pc->normal(k)) == 0.0));
        }
    }
    const auto check_load = [&](Load::Field f, const char* what) {
        check_column(load_field(simd, f), load_field(scalar, f), what, 0x1p-24);
    };
    check_load(Load::fx, "force x");
    check_load(Load::fy, "force y");
    check_load(Load::fz, "force z");
    check_load(Load::nx, "normal x");
    check_load(Load::ny, "normal y");
    check_load(Load::nz, "normal z");
    check_load(Load::overlap, "overlap");
    check_load(Load::elastic_overlap, "elastic overlap");
    check_column(simd.shear.x, scalar.shear.x, "shear x");
    check_column(simd.shear.y, scalar.shear.y, "shear y");
    check_column(simd.shear.z, scalar.shear.z, "shear z");
    if (c.contacts.tracks_birth_overlap)
        check_column(simd.birth_overlap, scalar.birth_overlap, "birth overlap");
    // The edge cases did what they are for (pair k is case k for k < 8).
    CHECK(scalar.overlap(1) == 0.0); // exactly touching: no contact
    CHECK(scalar.overlap(2) == 0.0);
    CHECK(scalar.overlap(3) == 0.0); // coincident centres: no normal, no force
    CHECK(norm(scalar.force(3)) == 0.0);
    CHECK(norm(scalar.shear.get(5)) == 0.0); // opened: spring forgotten
    CHECK(scalar.overlap(4) > 0.0);
    CHECK(scalar.overlap(7) > 0.0); // closed: pushes, and its spring starts
    CHECK(scalar.force(7).x != 0.0);
    // The spring of the sliding case, for the caller to see it truncated.
    sliding_seen = norm(scalar.shear.get(4));
}

} // namespace

TEST_CASE("Record lanes: a gathered line is the lanes' records transposed, and stored back",
          "[kernel]") {
    using L = Lanes<SimdDouble>;
    constexpr std::size_t stride = 16, width = L::width;
    std::vector<double, xsimd::aligned_allocator<double, 64>> records(40 * stride);
    std::vector<float, xsimd::aligned_allocator<float, 64>> float_out(width * 8);
    for (std::size_t i = 0; i < records.size(); ++i)
        records[i] = 1000.0 * double(i / stride) + double(i % stride); // particle, field
    // Repeated and out-of-order particles, as a pair list has them.
    const std::uint32_t index[8] = {7, 3, 3, 39, 0, 12, 7, 25};
    for (std::size_t line : {0, 1}) {
        SimdDouble fields[8];
        L::gather_line<stride>(records.data(), L::index(index), line, fields);
        for (std::size_t f = 0; f < 8; ++f)
            for (std::size_t l = 0; l < width; ++l) {
                INFO("line " << line << ", field " << f << ", lane " << l);
                CHECK(fields[f].get(l) == 1000.0 * index[l] + double(line * 8 + f));
            }
        L::store_float_lines(fields, float_out.data());
        for (std::size_t l = 0; l < width; ++l)
            for (std::size_t f = 0; f < 8; ++f) {
                const double field = 1000.0 * index[l] + double(line * 8 + f);
                CHECK(float_out[8 * l + f] == float(field)); // all exact in a float
            }
    }
    // Rounding: to nearest, as a scalar conversion rounds.
    SimdDouble fields[8];
    for (std::size_t f = 0; f < 8; ++f)
        fields[f] = SimdDouble(1.0 + (double(f) + 0.49) * 0x1p-23);
    L::store_float_lines(fields, float_out.data());
    for (std::size_t l = 0; l < width; ++l)
        for (std::size_t f = 0; f < 8; ++f)
            CHECK(float_out[8 * l + f] == float(1.0 + (double(f) + 0.49) * 0x1p-23));
}

TEST_CASE("mul_add rounds once where the build fuses, twice where it cannot, alike in a scalar "
          "and in every lane",
          "[kernel]") {
    // (1 + 2^-30)(1 - 2^-30) = 1 - 2^-60 rounds to 1 as a product: fused,
    // a b - 1 is -2^-60; multiplied, then added, it is 0.
    const double a = 1.0 + 0x1p-30, b = 1.0 - 0x1p-30, c = -1.0;
#if defined(__FMA__)
    const double expected = -0x1p-60;
#else
    const double expected = 0.0;
#endif
    CHECK(mul_add(a, b, c) == expected);
    const SimdDouble lanes = mul_add(SimdDouble(a), SimdDouble(b), SimdDouble(c));
    for (std::size_t l = 0; l < SimdDouble::size; ++l)
        CHECK(lanes.get(l) == expected);
    std::mt19937_64 random(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int k = 0; k < 1000; ++k) {
        alignas(64) double x[SimdDouble::size], y[SimdDouble::size], z[SimdDouble::size];
        for (std::size_t l = 0; l < SimdDouble::size; ++l)
            x[l] = u(random), y[l] = u(random), z[l] = u(random);
        const SimdDouble r = mul_add(SimdDouble::load_aligned(x), SimdDouble::load_aligned(y),
                                     SimdDouble::load_aligned(z));
        for (std::size_t l = 0; l < SimdDouble::size; ++l)
            REQUIRE(r.get(l) == mul_add(x[l], y[l], z[l]));
    }
}

TEST_CASE("SIMD pair kernel equals the scalar reference on random and edge-case pairs",
          "[kernel]") {
    for (int materials : {1, 3})
        for (bool birth : {false, true})
            for (std::uint64_t seed : {1u, 2u, 3u}) {
                INFO("materials " << materials << ", birth overlap " << birth << ", seed " << seed);
                const Case c = make_case(seed, materials, birth);
                const MaterialTable m = table(materials);
                double sliding_spring = 0.0;
                compare(c, m, 2e-7, sliding_spring);
                // The sliding case was truncated to the Coulomb limit.
                CHECK(sliding_spring < norm(Vec3{1e-4, -2e-4, 1e-4}));
                CHECK(sliding_spring > 0.0);
                double unused = 0.0;
                compare(c, m, 0.0, unused); // forces only, springs not advanced
            }
}

TEST_CASE("SIMD pair kernel equals the scalar reference without spin", "[kernel]") {
    Case c = make_case(7, 1, false);
    c.p.spin.clear(), c.p.torque.clear(), c.p.inv_inertia.clear();
    double unused = 0.0;
    compare(c, table(1), 2e-7, unused);
}

TEST_CASE("Separating halves: the inert overlap shrinks at its pace, no faster than the cap "
          "allows, the same in both kernels",
          "[kernel]") {
    const double dt = 2e-7;
    Case c = make_case(11, 1, true);
    c.contacts.birth_overlap_release = 1e-4; // a ten-thousandth of the smaller radius a step
    c.contacts.tracks_birth_cap = true;
    c.contacts.birth_cap.assign(c.contacts.size(), 0.0);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    std::vector<double> expected(c.contacts.size());
    std::size_t paced = 0, capped = 0;
    for (std::size_t k = 0; k < c.contacts.size(); ++k) {
        const std::size_t i = c.pairs.first[k], j = c.pairs.partner[k];
        const double overlap =
            c.p.radius[i] + c.p.radius[j] - norm(c.p.position.get(i) - c.p.position.get(j));
        const double born = c.contacts.birth_overlap[k];
        if (born <= 0.0 || overlap <= 0.0)
            continue;
        // Caps on either side of what the pace leaves to push.
        const double step = 1e-4 * std::min(c.p.radius[i], c.p.radius[j]);
        const double cap = (overlap - born) + step * (u01(rng) < 0.5 ? 0.25 : 4.0);
        c.contacts.birth_cap[k] = cap;
        const double closest = std::min(overlap, born);
        const double kept = std::max(closest - step, overlap - cap);
        (kept > closest - step ? capped : paced) += 1;
        expected[k] = std::max(kept, 0.0);
    }
    REQUIRE(paced > 3);
    REQUIRE(capped > 3);
    for (const ForceKernel kernel : {ForceKernel::simd, ForceKernel::scalar}) {
        PairContacts contacts = c.contacts;
        PairPacking packing;
        compute_pair_forces(ParticleBlocks{}, c.p, table(1), c.pairs, contacts, packing, dt,
                            kernel);
        INFO((kernel == ForceKernel::simd ? "SIMD" : "scalar") << " kernel");
        for (std::size_t k = 0; k < contacts.size(); ++k) {
            INFO("pair " << k);
            CHECK(contacts.birth_overlap[k] == Approx(expected[k]).margin(1e-18));
            if (expected[k] > 0.0) {
                CHECK(contacts.birth_cap[k] == c.contacts.birth_cap[k]);
                CHECK(contacts.elastic_overlap(k) <= c.contacts.birth_cap[k] * (1.0 + 1e-6));
            } else {
                CHECK(contacts.birth_cap[k] == 0.0);
            }
        }
    }
}

TEST_CASE("Grains of one material among several: their pair's constants, broadcast, give the "
          "lane-by-lane look-up's bits",
          "[kernel]") {
    // The table holds three materials (as a scene's walls and membrane add
    // theirs); the grains are all of the third, so the kernel broadcasts
    // one pair's constants. One far grain of the first material makes it
    // look each lane's pair up instead; it touches nothing, so every
    // contact must come out the same to the bit.
    const MaterialTable m = table(3);
    for (const ForceKernel kernel : {ForceKernel::simd, ForceKernel::scalar}) {
        Case shared = make_case(3, 1, false);
        std::fill(shared.p.material.begin(), shared.p.material.end(), 2u);
        Case looked_up = shared;
        std::mt19937_64 rng(5);
        add_particle(looked_up.p, Vec3{1.0, 1.0, 1.0}, 1e-3, rng, 0);
        looked_up.pairs.offset.push_back(looked_up.pairs.offset.back());
        if (!looked_up.pairs.reverse_offset.empty())
            looked_up.pairs.reverse_offset.push_back(looked_up.pairs.reverse_offset.back());
        Case other = shared; // the grains of the first material instead
        std::fill(other.p.material.begin(), other.p.material.end(), 0u);
        for (Case* c : {&shared, &looked_up, &other}) {
            PairPacking packing;
            compute_pair_forces(ParticleBlocks{}, c->p, m, c->pairs, c->contacts, packing, 2e-7,
                                kernel);
        }
        INFO((kernel == ForceKernel::simd ? "SIMD" : "scalar") << " kernel");
        REQUIRE(shared.contacts.loads == looked_up.contacts.loads);
        CHECK(shared.contacts.shear.x == looked_up.contacts.shear.x);
        CHECK(shared.contacts.shear.y == looked_up.contacts.shear.y);
        CHECK(shared.contacts.shear.z == looked_up.contacts.shear.z);
        // And the pair taken is the grains' own: the first material's is stiffer.
        std::size_t stiffer = 0, touching = 0;
        for (std::size_t k = 0; k < shared.contacts.size(); ++k)
            if (shared.contacts.overlap(k) > 0.0 && shared.contacts.load(k)[0] != 0.0) {
                ++touching;
                stiffer += norm(other.contacts.force(k)) > norm(shared.contacts.force(k));
            }
        CHECK(touching > 50);
        CHECK(stiffer == touching);
    }
}

namespace {

// A jittered lattice of grains pressed together, each in pairs on both
// sides of the list, and no walls, with the loads of one pair stage.
struct PressedLattice {
    Particles p;
    BroadPhase bp{BroadPhaseSettings{2e-4}};
    PairContacts contacts;
    ContactColumns no_walls;
};

PressedLattice pressed_lattice() {
    PressedLattice c;
    Particles& p = c.p;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
    for (int x = 0; x < 9; ++x)
        for (int y = 0; y < 9; ++y)
            for (int z = 0; z < 8; ++z)
                add_particle(p,
                             Vec3{2e-3 * x + 2e-5 * u(rng), 2e-3 * y + 2e-5 * u(rng),
                                  2e-3 * z + 2e-5 * u(rng)},
                             1e-3 * (1.0 + 0.02 * u01(rng)), rng, 0);
    c.bp.rebuild(p, {}, c.contacts, c.no_walls);
    REQUIRE(c.bp.pairs().size() > 1500);
    PairPacking packing;
    compute_pair_forces(ParticleBlocks{}, p, table(1), c.bp.pairs(), c.contacts, packing, 2e-7);
    std::size_t touching = 0;
    for (std::size_t k = 0; k < c.contacts.size(); ++k)
        touching += c.contacts.overlap(k) > 0.0;
    REQUIRE(touching > 1000);
    return c;
}

} // namespace

TEST_CASE("SIMD force sum equals the scalar sum bit for bit, and conserves momentum", "[kernel]") {
    const PressedLattice c = pressed_lattice();
    const Particles& p = c.p;
    const BroadPhase& bp = c.bp;
    const PairContacts& contacts = c.contacts;
    const ContactColumns& no_walls = c.no_walls;
    const MaterialTable m = table(1);

    const Vec3 g{0.0, 0.0, -9.81};
    for (bool spin : {true, false}) {
        INFO("spin " << spin);
        Particles simd = p, scalar = p;
        if (!spin)
            simd.spin = simd.torque = scalar.spin = scalar.torque = {};
        REQUIRE(simd.has_spin() == spin);
        sum_particle_forces(ParticleBlocks{}, simd, m, bp.pairs(), contacts, bp.wall_pairs(),
                            no_walls, g, {}, ForceKernel::simd);
        sum_particle_forces(ParticleBlocks{}, scalar, m, bp.pairs(), contacts, bp.wall_pairs(),
                            no_walls, g, {}, ForceKernel::scalar);
        Vec3 total_force{}, total_moment{}, weight{}, weight_moment{};
        double force_scale = 0.0;
        for (std::size_t i = 0; i < p.size(); ++i) {
            INFO("particle " << i);
            REQUIRE(simd.force.get(i).x == scalar.force.get(i).x);
            REQUIRE(simd.force.get(i).y == scalar.force.get(i).y);
            REQUIRE(simd.force.get(i).z == scalar.force.get(i).z);
            if (spin) {
                REQUIRE(simd.torque.get(i).x == scalar.torque.get(i).x);
                REQUIRE(simd.torque.get(i).y == scalar.torque.get(i).y);
                REQUIRE(simd.torque.get(i).z == scalar.torque.get(i).z);
                total_moment += cross(p.position.get(i), simd.force.get(i)) + simd.torque.get(i);
            }
            total_force += simd.force.get(i);
            weight += p.mass[i] * g;
            weight_moment += cross(p.position.get(i), p.mass[i] * g);
            force_scale += norm(simd.force.get(i));
        }
        // The pairs' forces cancel (each line is added to one side and
        // taken from the other), and so do their moments about the origin:
        // both sides' arms end at the same contact point.
        CHECK(norm(total_force - weight) <= 1e-12 * force_scale);
        if (spin)
            CHECK(norm(total_moment - weight_moment) <= 1e-12 * 0.02 * force_scale);
    }
}

TEST_CASE("SIMD particle stress equals the scalar sum bit for bit, and adds up to the contacts'",
          "[kernel][stress]") {
    const PressedLattice c = pressed_lattice();
    const PairList& pairs = c.bp.pairs();
    Particles simd = c.p, scalar = c.p;
    simd.stress.resize(c.p.size()), scalar.stress.resize(c.p.size());
    simd.octahedral_shear.assign(c.p.size(), 0.0), scalar.octahedral_shear = simd.octahedral_shear;
    sum_particle_stress(ParticleBlocks{}, simd, pairs, c.contacts, c.bp.wall_pairs(), c.no_walls,
                        {}, ForceKernel::simd);
    sum_particle_stress(ParticleBlocks{}, scalar, pairs, c.contacts, c.bp.wall_pairs(), c.no_walls,
                        {}, ForceKernel::scalar);
    const auto columns = [](const Particles& p) {
        return std::array{&p.stress.xx, &p.stress.yy, &p.stress.zz,       &p.stress.xy,
                          &p.stress.xz, &p.stress.yz, &p.octahedral_shear};
    };
    for (std::size_t col = 0; col < 7; ++col)
        for (std::size_t i = 0; i < c.p.size(); ++i) {
            INFO("column " << col << ", particle " << i);
            REQUIRE((*columns(simd)[col])[i] == (*columns(scalar)[col])[i]);
        }
    // Summed over the grains, volume times stress is sym(d (x) f) over the
    // pairs, d the centre-to-centre vector from the partner (both arms end
    // at the contact point): the positions give d, not the lines' overlaps.
    double total[6] = {}, expected[6] = {}, scale = 0.0;
    for (std::size_t i = 0; i < c.p.size(); ++i) {
        const double r = c.p.radius[i], v = 4.0 / 3.0 * std::numbers::pi * r * r * r;
        const double s[6] = {simd.stress.xx[i], simd.stress.yy[i], simd.stress.zz[i],
                             simd.stress.xy[i], simd.stress.xz[i], simd.stress.yz[i]};
        for (int e = 0; e < 6; ++e)
            total[e] += v * s[e];
    }
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        const Vec3 d = c.p.position.get(pairs.first[k]) - c.p.position.get(pairs.partner[k]);
        const Vec3 f = c.contacts.force(k);
        const double dxf[6] = {d.x * f.x,
                               d.y * f.y,
                               d.z * f.z,
                               0.5 * (d.x * f.y + d.y * f.x),
                               0.5 * (d.x * f.z + d.z * f.x),
                               0.5 * (d.y * f.z + d.z * f.y)};
        for (int e = 0; e < 6; ++e)
            expected[e] += dxf[e];
        scale += norm(d) * norm(f);
    }
    REQUIRE(scale > 0.0);
    for (int e = 0; e < 6; ++e) {
        INFO("component " << e);
        CHECK(std::abs(total[e] - expected[e]) <= 1e-6 * scale);
    }
    // Compressed on every axis: compression is positive.
    CHECK(expected[0] > 0.1 * scale / 3.0);
}

namespace {

// Grains against a floor, a tilted plane and a cylinder's mantle (a wide
// one, and one narrower than a grain for centres on its axis), one wall
// contact each, with the wall kernel's edge cases among random contacts.
struct WallCase {
    Particles p;
    std::vector<WallDef> walls;
    WallPairList pairs;
    ContactColumns contacts;
};

WallCase make_wall_case(std::uint64_t seed, int materials) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
    WallCase c;
    WallDef floor;
    floor.name = "floor";
    WallDef tilted;
    tilted.name = "tilted", tilted.material = std::uint32_t(materials - 1);
    tilted.point = {0.0, 0.0, 0.01};
    tilted.normal = (1.0 / std::sqrt(3.0)) * Vec3{1.0, 1.0, 1.0};
    tilted.velocity = {0.01, 0.0, -0.02};
    WallDef mould;
    mould.name = "mould", mould.kind = WallKind::cylinder;
    mould.radius = 0.02, mould.height = 0.05, mould.velocity = {0.0, 0.0, 0.03};
    WallDef needle = mould;
    needle.name = "needle", needle.radius = 0.0015;
    c.walls = {floor, tilted, mould, needle};
    std::vector<std::uint32_t> wall_of;
    std::vector<Vec3> springs;
    for (int k = 0; k < 203; ++k) {
        const double r = 0.002 * (0.5 + u01(rng));
        const double overlap = r * 1e-3 * u01(rng);
        Vec3 spring{1e-7 * u(rng), 1e-7 * u(rng), 1e-7 * u(rng)};
        std::uint32_t w = static_cast<std::uint32_t>(rng() % 3);
        Vec3 x{0.01 * u(rng), 0.01 * u(rng), 0.005 + 0.04 * u01(rng)};
        const int edge = k < 8 ? k : static_cast<int>(rng() % 16);
        if (edge == 1) // exactly touching the floor: no contact
            w = 0, x = {0.0, 0.0, r};
        else if (edge == 2) // on the needle's axis: some direction, and a push
            w = 3, x.x = x.y = 0.0;
        else if (edge == 3) // beyond the mould's top: not in contact
            w = 2, x = {0.02 - 0.5 * r, 0.0, 0.05 + 1e-4};
        else if (edge == 4) // a spring far past the Coulomb limit: sliding
            spring = {1e-4, -2e-4, 1e-4};
        else if (edge == 5) // just apart: the spring is forgotten
            w = 0, x.z = r * (1.0 + 1e-6);
        if (edge != 1 && edge != 2 && edge != 3 && edge != 5) {
            // Touching its wall by `overlap`.
            if (w == 0)
                x.z = r - overlap;
            else if (w == 1)
                x = x - (dot(x - tilted.point, tilted.normal) - r + overlap) * tilted.normal;
            else {
                const double a = 2.0 * 3.14159265358979 * u01(rng);
                const double out = mould.radius - r + overlap;
                x.x = out * std::cos(a), x.y = out * std::sin(a);
            }
        }
        add_particle(c.p, x, r, rng, static_cast<std::uint32_t>(rng() % materials));
        wall_of.push_back(w);
        springs.push_back(spring);
    }
    // Five grains far from every wall close the list, with no wall contact.
    const std::size_t walled = c.p.size();
    for (int k = 0; k < 5; ++k)
        add_particle(c.p, {0.0, 0.0, 0.02 + 0.005 * k}, 0.001, rng, 0);
    c.pairs.offset.push_back(0);
    for (std::uint32_t i = 0; i < c.p.size(); ++i) {
        if (i < walled) {
            c.pairs.particle.push_back(i);
            c.pairs.wall.push_back(wall_of[i]);
        }
        c.pairs.offset.push_back(static_cast<std::uint32_t>(c.pairs.particle.size()));
    }
    c.contacts.resize(c.pairs.size());
    for (std::size_t k = 0; k < springs.size(); ++k)
        c.contacts.shear.set(k, springs[k]);
    return c;
}

} // namespace

TEST_CASE("SIMD wall kernel equals the scalar reference, at any split into blocks", "[kernel]") {
    for (int materials : {1, 3})
        for (std::uint64_t seed : {1u, 2u}) {
            INFO("materials " << materials << ", seed " << seed);
            const WallCase c = make_wall_case(seed, materials);
            const MaterialTable m = table(materials);
            const std::size_t n = c.p.size();
            PairPacking packing;
            size_pair_packing(packing, n);
            pack_partners(c.p, 0, n, 2e-7, packing);
            ContactColumns simd = c.contacts, scalar = c.contacts;
            const auto grains = shared_material(c.p.material);
            wall_forces(c.p, m, c.walls, c.pairs, simd, packing, 2e-7, 0, n, grains,
                        ForceKernel::simd);
            wall_forces(c.p, m, c.walls, c.pairs, scalar, packing, 2e-7, 0, n, grains,
                        ForceKernel::scalar);
            check_column(simd.force.x, scalar.force.x, "force x");
            check_column(simd.force.y, scalar.force.y, "force y");
            check_column(simd.force.z, scalar.force.z, "force z");
            check_column(simd.normal.x, scalar.normal.x, "normal x");
            check_column(simd.normal.z, scalar.normal.z, "normal z");
            check_column(simd.shear.x, scalar.shear.x, "shear x");
            check_column(simd.shear.z, scalar.shear.z, "shear z");
            check_column(simd.overlap, scalar.overlap, "overlap");
            // The edge cases did what they are for (grain k is case k for k < 8).
            CHECK(scalar.overlap[1] == 0.0);
            CHECK(scalar.overlap[2] > 0.0);
            CHECK(norm(scalar.normal.get(2)) == Approx(1.0));
            CHECK(scalar.normal.get(2).z == 0.0);
            CHECK(scalar.overlap[3] == 0.0);
            CHECK(norm(scalar.force.get(3)) == 0.0);
            CHECK(norm(scalar.shear.get(5)) == 0.0);
            CHECK(scalar.overlap[0] > 0.0);
            CHECK(scalar.overlap[6] > 0.0);
            // Sliding: the tangential force sits on the Coulomb limit, mu
            // times the elastic Hertz force.
            const Vec3 f4 = scalar.force.get(4), n4 = scalar.normal.get(4);
            const HertzMindlin::Constants& cc =
                m.pair<HertzMindlin>(c.p.material[4], c.walls[c.pairs.wall[4]].material);
            const double d4 = scalar.overlap[4], r4 = c.p.radius[4];
            const double hertz = 4.0 / 3.0 * cc.e_star * std::sqrt(r4 * d4) * d4;
            CHECK(norm(scalar.shear.get(4)) < norm(Vec3{1e-4, -2e-4, 1e-4}));
            CHECK(norm(f4 - dot(f4, n4) * n4) == Approx(cc.friction * hertz).epsilon(1e-9));
            // Blocks that split the list anywhere, and a last one with no
            // wall contact of its own, give the same bits as one block.
            for (std::size_t split : {std::size_t(1), std::size_t(13), n - 7, n - 5, n - 1}) {
                INFO("split at " << split);
                ContactColumns blocks = c.contacts;
                wall_forces(c.p, m, c.walls, c.pairs, blocks, packing, 2e-7, 0, split, grains,
                            ForceKernel::simd);
                wall_forces(c.p, m, c.walls, c.pairs, blocks, packing, 2e-7, split, n, grains,
                            ForceKernel::simd);
                CHECK(blocks.force.x == simd.force.x);
                CHECK(blocks.shear.y == simd.shear.y);
                CHECK(blocks.overlap == simd.overlap);
            }
        }
}

TEST_CASE("The kick's batches and single lanes agree to the bit, at any split", "[kernel]") {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    Particles p;
    for (int i = 0; i < 203; ++i)
        add_particle(p, {u(rng), u(rng), u(rng)}, 0.001 * (1.5 + u(rng)), rng, 0);
    const double dt = 2e-7;
    Particles whole = p;
    kick(whole, 0, p.size(), dt);
    for (std::size_t i = 0; i < p.size(); ++i) {
        // Velocity Verlet's half kick: v + dt/2 F/m, w + dt/2 M/I.
        const Vec3 v = p.velocity.get(i) + (0.5 * dt * p.inv_mass[i]) * p.force.get(i);
        const Vec3 w = p.spin.get(i) + (0.5 * dt * p.inv_inertia[i]) * p.torque.get(i);
        CHECK(norm(whole.velocity.get(i) - v) <= 1e-15 * norm(v));
        CHECK(norm(whole.spin.get(i) - w) <= 1e-15 * norm(w));
    }
    for (std::size_t split : {std::size_t(1), std::size_t(5), std::size_t(77)}) {
        INFO("split at " << split);
        Particles parts = p;
        kick(parts, 0, split, dt);
        kick(parts, split, p.size(), dt);
        CHECK(parts.velocity.x == whole.velocity.x);
        CHECK(parts.velocity.z == whole.velocity.z);
        CHECK(parts.spin.y == whole.spin.y);
    }
}
