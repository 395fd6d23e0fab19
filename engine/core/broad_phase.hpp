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
    // > 0 and < skin: the stages evaluate only the candidates closer than
    // R_i + R_j + contact_margin, pruned again from the Verlet list when a
    // particle has moved half the margin (GROMACS's dynamic pruning), m.
    double contact_margin = 0.0;
};

// The contact margin, as a fraction of the skin, when a scene sets none
// (docs/performance.md, "The contact list").
inline constexpr double default_contact_margin = 0.1;

// The largest squared displacements of a range of particles since the last
// build of the Verlet list and since the last pruning of the contact list.
struct Displacement2 {
    double since_build = 0.0;
    double since_prune = 0.0;
};

// Everything a broad phase carries from step to step (the lists and what
// decides the next rebuild): a checkpoint saves it whole, so a resumed run
// rebuilds exactly when the uninterrupted one does.
struct BroadPhaseState {
    PairList pairs; // the contact list the stages evaluate
    WallPairList wall_pairs;
    Vec3Column position_at_build;
    std::vector<Vec3> wall_point_at_build;
    std::vector<double> wall_radius_at_build;
    std::uint64_t rebuilds = 0;
    int steps_since_build = 0;
    std::size_t levels_used = 0;
    // With a contact margin: the Verlet list the contact list is pruned
    // from, each contact-list pair's index in it, and the positions at the
    // last pruning. Empty without one (the Verlet list is the contact list).
    PairList candidates;
    std::vector<std::uint32_t> candidate_of;
    Vec3Column position_at_prune;
    std::uint64_t prunes = 0;
};

class BroadPhase {
public:
    explicit BroadPhase(BroadPhaseSettings settings) : settings_(settings) {}

    // The largest squared displacements among particles first ... last - 1
    // since the last build and the last pruning (infinite when the particles
    // changed in number): the drift stage takes them per block, where the
    // positions are in cache.
    Displacement2 displacement2(const Particles& p, std::size_t first, std::size_t last) const;
    // Given the largest since the build over all particles.
    bool needs_rebuild(const Particles& p, const std::vector<WallDef>& walls,
                       double max_displacement2) const;
    // Given the largest since the pruning: a particle has moved half the
    // contact margin, so a pair left out might now touch.
    bool needs_prune(double max_displacement2_since_prune) const;
    // Prunes the contact list again from the Verlet list, carrying the
    // contacts' springs (a pair left out touches no partner, so has none).
    void prune(const Particles& p, PairContacts& pair_contacts);
    // Rebuilds both lists; contacts are resized to the new lists with their
    // springs carried over by (id, id) and (id, wall). When the storage was
    // reordered since the last build, `ids_of_old_lists` gives the particles'
    // ids in the order the current lists index (engine/core/morton.hpp).
    void rebuild(const Particles& p, const std::vector<WallDef>& walls, PairContacts& pair_contacts,
                 ContactColumns& wall_contacts,
                 const std::vector<std::uint64_t>* ids_of_old_lists = nullptr);
    void count_step() { ++steps_since_build_; }

    // The contact list: every pair that may touch before the next pruning
    // (or rebuild), by first particle and ascending partner.
    const PairList& pairs() const { return pairs_; }
    // The Verlet list it is pruned from, and each of its pairs' index there
    // (the same list, and none, without a contact margin).
    const PairList& candidates() const { return pruning() ? candidates_ : pairs_; }
    const std::vector<std::uint32_t>& candidate_of() const { return candidate_of_; }
    bool pruning() const {
        return settings_.contact_margin > 0.0 && settings_.contact_margin < settings_.skin;
    }
    std::uint64_t prunes() const { return prunes_; }
    const WallPairList& wall_pairs() const { return wall_pairs_; }
    std::uint64_t rebuilds() const { return rebuilds_; }
    double skin() const { return settings_.skin; }
    // How far beyond touching the contact list reaches: the margin when
    // pruning, else the skin.
    double contact_reach() const { return pruning() ? settings_.contact_margin : settings_.skin; }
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
                levels_used_,
                candidates_,
                candidate_of_,
                position_at_prune_,
                prunes_};
    }
    // A state saved without a contact list of its own (by a build without
    // pruning, or checkpoint version 6) starts pruning from its Verlet list.
    void restore(BroadPhaseState s);

private:
    void build_pairs(const Particles& p);
    void build_pairs_single(const Particles& p);
    void build_pairs_hierarchical(const Particles& p);
    void prune_candidates(const Particles& p);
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
    PairList candidates_;
    std::vector<std::uint32_t> candidate_of_;
    Vec3Column position_at_prune_;
    std::uint64_t prunes_ = 0;

    // Grid scratch, kept to avoid reallocating on every rebuild.
    std::vector<std::uint32_t> cell_of_, cell_start_, cell_particles_;
    std::vector<std::uint64_t> cell_table_; // hashed cells: key, or empty_cell
    std::vector<std::uint32_t> cell_table_index_;
};

} // namespace crumble
