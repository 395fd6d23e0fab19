#pragma once
// Contact data, one entry per candidate pair of the neighbour list (or per
// candidate sphere–wall pair), in structure-of-arrays form. The force stages
// write force/normal/overlap; the reduction and stress stages read them.

#include "engine/particles.hpp"

#include <cstdint>
#include <vector>

namespace crumble {

struct ContactColumns {
    Vec3Column shear;            // tangential spring displacement: the contact's history
    Vec3Column force;            // on the pair's first particle (or the walled particle)
    Vec3Column normal;           // unit, from the partner (or wall) to the first particle
    std::vector<double> overlap; // 0 while the pair does not touch
    // Breakable scenes with relaxed sibling contacts: the overlap a pair of
    // fragments was born with, which exerts no force (engine/breakage.hpp).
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
