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

// Everything a broad phase carries from step to step (the lists and what
// decides the next rebuild): a checkpoint saves it whole, so a resumed run
// rebuilds exactly when the uninterrupted one does.
struct BroadPhaseState {
    PairList pairs;
    WallPairList wall_pairs;
    Vec3Column position_at_build;
    std::vector<Vec3> wall_point_at_build;
    std::vector<double> wall_radius_at_build;
    std::uint64_t rebuilds = 0;
    int steps_since_build = 0;
};

class BroadPhase {
public:
    explicit BroadPhase(BroadPhaseSettings settings) : settings_(settings) {}

    bool needs_rebuild(const Particles& p, const std::vector<WallDef>& walls) const;
    // Rebuilds both lists; contacts are resized to the new lists with their
    // springs carried over by (id, id) and (id, wall).
    void rebuild(const Particles& p, const std::vector<WallDef>& walls,
                 ContactColumns& pair_contacts, ContactColumns& wall_contacts);
    void count_step() { ++steps_since_build_; }

    const PairList& pairs() const { return pairs_; }
    const WallPairList& wall_pairs() const { return wall_pairs_; }
    std::uint64_t rebuilds() const { return rebuilds_; }
    double skin() const { return settings_.skin; }

    BroadPhaseState state() const {
        return {pairs_,
                wall_pairs_,
                position_at_build_,
                wall_point_at_build_,
                wall_radius_at_build_,
                rebuilds_,
                steps_since_build_};
    }
    void restore(BroadPhaseState s) {
        pairs_ = std::move(s.pairs), wall_pairs_ = std::move(s.wall_pairs);
        position_at_build_ = std::move(s.position_at_build);
        wall_point_at_build_ = std::move(s.wall_point_at_build);
        wall_radius_at_build_ = std::move(s.wall_radius_at_build);
        rebuilds_ = s.rebuilds, steps_since_build_ = s.steps_since_build;
    }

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
