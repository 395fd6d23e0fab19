#pragma once
// Contact data, one entry per candidate pair of the neighbour list (or per
// candidate sphere–wall pair). The force stages write force/normal/overlap;
// the reduction and stress stages read them.

#include "engine/core/particles.hpp"

#include <xsimd/memory/xsimd_aligned_allocator.hpp>

#include <cstdint>
#include <vector>

namespace crumble {

// Sphere–wall and membrane contacts, in structure-of-arrays form.
struct ContactColumns {
    Vec3Column shear;            // tangential spring displacement: the contact's history
    Vec3Column force;            // on the pair's first particle (or the walled particle)
    Vec3Column normal;           // unit, from the partner (or wall) to the first particle
    std::vector<double> overlap; // 0 while the pair does not touch
    // Breakable scenes with relaxed sibling contacts: the overlap a pair of
    // fragments was born with, which exerts no force (engine/breakage/breakage.hpp).
    // Like the spring, it is history and survives rebuilds.
    std::vector<double> birth_overlap;
    bool tracks_birth_overlap = false;

    void resize(std::size_t n) {
        shear.resize(n), force.resize(n), normal.resize(n);
        overlap.assign(n, 0.0);
        if (tracks_birth_overlap)
            birth_overlap.assign(n, 0.0);
    }
    std::size_t size() const { return overlap.size(); }
    // The part of the overlap that stores energy and pushes.
    double elastic_overlap(std::size_t k) const {
        return tracks_birth_overlap ? overlap[k] - birth_overlap[k] : overlap[k];
    }
};

// Sphere pairs' contacts, in list order. The spring and the birth overlap
// are history, kept from step to step and across rebuilds, in double
// columns. What a step computes of a pair, its load, fills a 32-byte line
// of its own, which the pair kernel writes whole and the force sum reads
// whole: as seven columns beside the loads the kernel wrote eleven streams a
// pair, and dense-60 ran 1.18x slower (docs/performance.md).
//
// A load is float: it is recomputed every step from double positions, so
// nothing accumulates in it, and a float keeps a contact's force, normal and
// overlap to 6e-8 of themselves (the overlap is taken in double first, so a
// fragment's 3e-8 m overlap keeps its 7 digits). The per-particle sums stay
// double. Half the bytes of double lines: the pair kernel and the force sum
// are bound by those bytes (docs/performance.md, session 7).
struct PairContacts {
    // A load line: the force on the first particle, the unit normal from the
    // partner to it, the overlap (0 while the pair does not touch) and the
    // part of it that pushes (less than the overlap for fragments born
    // overlapping; taken in double, where it is a difference of two close
    // numbers). The contact point lies R - overlap/2 from each centre.
    struct Load {
        // Two halves of four: force and overlap, normal and elastic overlap.
        enum Field : std::size_t { fx, fy, fz, overlap, nx, ny, nz, elastic_overlap };
        static constexpr std::size_t stride = 8; // 32 bytes
    };
    Vec3Column shear; // tangential spring displacement
    // Breakable scenes with relaxed sibling contacts: the overlap a pair of
    // fragments was born with, which exerts no force (engine/breakage/breakage.hpp).
    std::vector<double> birth_overlap;
    bool tracks_birth_overlap = false;
    // sibling_contact = "separating": the inert overlap each pair loses per
    // step that advances the springs, over its smaller radius (0: kept). A
    // setting of the scene, not history: the simulation sets it.
    double birth_overlap_release = 0.0;
    // sibling_contact = "separating_capped": the most elastic overlap a pair
    // may take while its inert part is released (history, like the inert
    // part; 0 once that part has gone).
    std::vector<double> birth_cap;
    bool tracks_birth_cap = false;
    std::vector<float, xsimd::aligned_allocator<float, 64>> loads;

    void resize(std::size_t n) {
        shear.resize(n);
        loads.assign(n * Load::stride, 0.0f);
        if (tracks_birth_overlap)
            birth_overlap.assign(n, 0.0);
        if (tracks_birth_cap)
            birth_cap.assign(n, 0.0);
    }
    std::size_t size() const { return shear.x.size(); }
    const float* load(std::size_t k) const { return loads.data() + k * Load::stride; }
    Vec3 force(std::size_t k) const {
        const float* l = load(k);
        return {l[Load::fx], l[Load::fy], l[Load::fz]};
    }
    Vec3 normal(std::size_t k) const {
        const float* l = load(k);
        return {l[Load::nx], l[Load::ny], l[Load::nz]};
    }
    double overlap(std::size_t k) const { return load(k)[Load::overlap]; }
    // The part of the overlap that stores energy and pushes.
    double elastic_overlap(std::size_t k) const { return load(k)[Load::elastic_overlap]; }
};

// Candidate sphere pairs in compressed rows over the first particle i, with
// partners j > i in ascending order, and the transpose (for each particle,
// the pairs in which it is the partner, in ascending pair order). Summing a
// particle's forces over both in that fixed order needs no atomics and gives
// the same bits at any thread count.
struct PairList {
    std::vector<std::uint32_t> offset;         // size n+1
    std::vector<std::uint32_t> first;          // per pair: i
    std::vector<std::uint32_t> partner;        // per pair: j
    std::vector<std::uint32_t> reverse_offset; // size n+1
    std::vector<std::uint32_t> reverse_pair;   // pair indices, grouped by partner

    std::size_t size() const { return partner.size(); }
};

// Candidate sphere–wall pairs in compressed rows over the particle.
struct WallPairList {
    std::vector<std::uint32_t> offset;   // size n+1
    std::vector<std::uint32_t> particle; // per pair
    std::vector<std::uint32_t> wall;     // per pair

    std::size_t size() const { return wall.size(); }
};

// A particle's contacts with a boundary other than the walls (the membrane,
// whose `wall` is the triangle): absent when both are null.
struct BoundaryContacts {
    const WallPairList* pairs = nullptr;
    const ContactColumns* contacts = nullptr;
};

} // namespace crumble
