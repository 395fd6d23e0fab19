#pragma once
// Broad phase: a uniform cell grid feeding a Verlet neighbour list with a
// skin. The list holds every pair closer than R_i + R_j + skin and is rebuilt
// only when some particle has moved more than half the skin since the last
// build (or a wall has moved enough to close the gap), so between rebuilds no
// contact can appear that the list does not hold. Tangential springs are
// carried across a rebuild by the particles' stable ids.

#include "engine/contacts.hpp"
#include "engine/walls.hpp"

#include <cstdint>
#include <vector>

namespace crumble {

struct BroadPhaseSettings {
    double skin = 0.0;     // m
    int rebuild_every = 0; // > 0: rebuild every that many steps whatever moved (tests)
};

class BroadPhase {
public:
    explicit BroadPhase(BroadPhaseSettings settings) : settings_(settings) {}

    bool needs_rebuild(const Particles& p, const std::vector<WallDef>& walls) const;
    // Rebuilds both lists; contacts are resized to the new lists with their
    // springs carried over by (id, id) and (id, wall). When the storage was
    // reordered since the last build, `ids_of_old_lists` gives the particles'
    // ids in the order the current lists index (engine/morton.hpp).
    void rebuild(const Particles& p, const std::vector<WallDef>& walls,
                 ContactColumns& pair_contacts, ContactColumns& wall_contacts,
                 const std::vector<std::uint64_t>* ids_of_old_lists = nullptr);
    void count_step() { ++steps_since_build_; }

    const PairList& pairs() const { return pairs_; }
    const WallPairList& wall_pairs() const { return wall_pairs_; }
    std::uint64_t rebuilds() const { return rebuilds_; }
    double skin() const { return settings_.skin; }

private:
    void build_pairs(const Particles& p);
    void build_wall_pairs(const Particles& p, const std::vector<WallDef>& walls);

    BroadPhaseSettings settings_;
    PairList pairs_;
    WallPairList wall_pairs_;
    Vec3Column position_at_build_;
    std::vector<Vec3> wall_point_at_build_;
    std::vector<double> wall_radius_at_build_;
    std::uint64_t rebuilds_ = 0;
    int steps_since_build_ = 0;

    // Grid scratch, kept to avoid reallocating on every rebuild.
    std::vector<std::uint32_t> cell_of_, cell_start_, cell_particles_;
};

} // namespace crumble
