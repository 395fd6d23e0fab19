#pragma once
// Broad phase: a cell grid feeding a Verlet neighbour list with a skin.
// The list holds every pair closer than R_i + R_j + skin and is rebuilt only
// when some particle has moved more than half the skin since the last build
// (or a wall has moved enough to close the gap), so between rebuilds no
// contact can appear that the list does not hold. Tangential springs are
// carried across a rebuild by the particles' stable ids.
//
// Two grids fill the same list (the same pairs in the same order):
// - single: one uniform grid with cells as wide as the largest cutoff. Every
//   particle scans the 27 cells around it, so a fragment 400 times smaller
//   than a grain scans a volume of about 10^8 of its own, and the cost per
//   particle grows with the number of spheres in a grain-sized cell (46-fold
//   from size ratio 1 to 332 in docs/performance.md).
// - hierarchical (Ogarko & Luding 2012, as MercuryDPM's HGrid): levels of
//   cells doubling in width from the smallest cutoff up; each particle lives
//   in the finest level whose cells are as wide as its own cutoff, and
//   searches its own level and the coarser ones, a few cells each, so each
//   pair is found once, by its smaller particle. A level with few more cells
//   over the box than particles is a dense array; a finer one is hashed, so
//   it costs what its particles do, not what the box does.

#include "engine/core/contacts.hpp"
#include "engine/core/walls.hpp"

#include <cstdint>
#include <vector>

namespace crumble {

enum class GridKind { single, hierarchical };

struct BroadPhaseSettings {
    double skin = 0.0;     // m
    int rebuild_every = 0; // > 0: rebuild every that many steps whatever moved (tests)
    GridKind grid = GridKind::hierarchical;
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
    std::size_t levels_used = 0;
};

class BroadPhase {
public:
    explicit BroadPhase(BroadPhaseSettings settings) : settings_(settings) {}

    // The largest squared displacement among particles first ... last - 1
    // since the last build (infinite when the particles changed in number):
    // the drift stage takes it per block, where the positions are in cache.
    double displacement2_since_build(const Particles& p, std::size_t first, std::size_t last) const;
    // Given the largest of those over all particles.
    bool needs_rebuild(const Particles& p, const std::vector<WallDef>& walls,
                       double max_displacement2) const;
    // Rebuilds both lists; contacts are resized to the new lists with their
    // springs carried over by (id, id) and (id, wall). When the storage was
    // reordered since the last build, `ids_of_old_lists` gives the particles'
    // ids in the order the current lists index (engine/core/morton.hpp).
    void rebuild(const Particles& p, const std::vector<WallDef>& walls, PairContacts& pair_contacts,
                 ContactColumns& wall_contacts,
                 const std::vector<std::uint64_t>* ids_of_old_lists = nullptr);
    void count_step() { ++steps_since_build_; }

    const PairList& pairs() const { return pairs_; }
    const WallPairList& wall_pairs() const { return wall_pairs_; }
    std::uint64_t rebuilds() const { return rebuilds_; }
    double skin() const { return settings_.skin; }
    GridKind grid() const { return settings_.grid; }
    // Levels of the hierarchical grid that held particles at the last build
    // (1 for the single grid).
    std::size_t levels_used() const { return levels_used_; }

    BroadPhaseState state() const {
        return {pairs_,
                wall_pairs_,
                position_at_build_,
                wall_point_at_build_,
                wall_radius_at_build_,
                rebuilds_,
                steps_since_build_,
                levels_used_};
    }
    void restore(BroadPhaseState s) {
        pairs_ = std::move(s.pairs), wall_pairs_ = std::move(s.wall_pairs);
        position_at_build_ = std::move(s.position_at_build);
        wall_point_at_build_ = std::move(s.wall_point_at_build);
        wall_radius_at_build_ = std::move(s.wall_radius_at_build);
        rebuilds_ = s.rebuilds, steps_since_build_ = s.steps_since_build;
        levels_used_ = s.levels_used;
    }

private:
    void build_pairs(const Particles& p);
    void build_pairs_single(const Particles& p);
    void build_pairs_hierarchical(const Particles& p);
    void finish_pairs(std::size_t n);
    void build_wall_pairs(const Particles& p, const std::vector<WallDef>& walls);

    BroadPhaseSettings settings_;
    PairList pairs_;
    WallPairList wall_pairs_;
    Vec3Column position_at_build_;
    std::vector<Vec3> wall_point_at_build_;
    std::vector<double> wall_radius_at_build_;
    std::uint64_t rebuilds_ = 0;
    int steps_since_build_ = 0;
    std::size_t levels_used_ = 0;

    // Grid scratch, kept to avoid reallocating on every rebuild.
    std::vector<std::uint32_t> cell_of_, cell_start_, cell_particles_;
    std::vector<std::uint64_t> cell_table_; // hashed cells: key, or empty_cell
    std::vector<std::uint32_t> cell_table_index_;
};

} // namespace crumble
