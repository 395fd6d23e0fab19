#include "engine/core/broad_phase.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>

namespace crumble {

namespace {

// Fixed-size blocks make the build's output independent of the thread count.
constexpr std::size_t block_size = 512;

struct IdPairKey {
    std::uint64_t a, b;
    auto operator<=>(const IdPairKey&) const = default;
};

struct SavedHistory {
    IdPairKey key;
    Vec3 shear;
    double birth_overlap;
    double birth_cap;
    bool operator<(const SavedHistory& o) const { return key < o.key; }
};

// The history of the pairs that carry one (a spring, a birth overlap), keyed
// independently of storage order.
template <class Contacts, class KeyOf>
std::vector<SavedHistory> save_history(const Contacts& c, KeyOf key_of) {
    std::vector<SavedHistory> saved;
    for (std::size_t k = 0; k < c.size(); ++k) {
        const Vec3 s = c.shear.get(k);
        const double born = c.tracks_birth_overlap ? c.birth_overlap[k] : 0.0;
        double cap = 0.0;
        if constexpr (requires { c.birth_cap; })
            cap = c.tracks_birth_cap ? c.birth_cap[k] : 0.0;
        if (s.x != 0.0 || s.y != 0.0 || s.z != 0.0 || born != 0.0)
            saved.push_back({key_of(k), s, born, cap});
    }
    std::sort(saved.begin(), saved.end());
    return saved;
}

template <class Contacts, class KeyOf>
void restore_history(Contacts& c, const std::vector<SavedHistory>& saved, KeyOf key_of) {
    if (saved.empty())
        return;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, c.size(), 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t k = r.begin(); k != r.end(); ++k) {
                              const SavedHistory probe{key_of(k), {}, 0.0, 0.0};
                              auto it = std::lower_bound(saved.begin(), saved.end(), probe);
                              if (it != saved.end() && it->key == probe.key) {
                                  c.shear.set(k, it->shear);
                                  if (c.tracks_birth_overlap)
                                      c.birth_overlap[k] = it->birth_overlap;
                                  if constexpr (requires { c.birth_cap; })
                                      if (c.tracks_birth_cap)
                                          c.birth_cap[k] = it->birth_cap;
                              }
                          }
                      });
}

// Gathers per-particle candidate lists built block by block into rows.
template <class Fill>
void build_rows(std::size_t n, std::vector<std::uint32_t>& offset, Fill fill,
                std::vector<std::uint32_t>& flat) {
    const std::size_t blocks = (n + block_size - 1) / block_size;
    std::vector<std::vector<std::uint32_t>> block_items(blocks);
    std::vector<std::vector<std::uint32_t>> block_counts(blocks);
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
        const std::size_t lo = b * block_size, hi = std::min(n, lo + block_size);
        auto& items = block_items[b];
        auto& counts = block_counts[b];
        counts.resize(hi - lo);
        for (std::size_t i = lo; i < hi; ++i) {
            const std::size_t before = items.size();
            fill(i, items);
            counts[i - lo] = static_cast<std::uint32_t>(items.size() - before);
        }
    });
    offset.assign(n + 1, 0);
    for (std::size_t b = 0; b < blocks; ++b)
        for (std::size_t k = 0; k < block_counts[b].size(); ++k)
            offset[b * block_size + k + 1] = block_counts[b][k];
    for (std::size_t i = 0; i < n; ++i)
        offset[i + 1] += offset[i];
    flat.resize(offset[n]);
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
        std::copy(block_items[b].begin(), block_items[b].end(),
                  flat.begin() + offset[b * block_size]);
    });
}

struct Bounds {
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    double r_min = INFINITY, r_max = 0.0;
};

Bounds bounds(const Particles& p) {
    Bounds b;
    for (std::size_t i = 0; i < p.size(); ++i) {
        b.lo = {std::min(b.lo.x, p.position.x[i]), std::min(b.lo.y, p.position.y[i]),
                std::min(b.lo.z, p.position.z[i])};
        b.hi = {std::max(b.hi.x, p.position.x[i]), std::max(b.hi.y, p.position.y[i]),
                std::max(b.hi.z, p.position.z[i])};
        b.r_min = std::min(b.r_min, p.radius[i]);
        b.r_max = std::max(b.r_max, p.radius[i]);
    }
    return b;
}

// A hierarchical cell's key: level in the top 7 bits, then 19 bits per axis.
constexpr std::int64_t max_cell_coord = (std::int64_t{1} << 19) - 1;
constexpr std::uint64_t empty_cell = ~std::uint64_t{0}; // level 127: never used

constexpr std::uint64_t cell_key(std::uint64_t level, std::int64_t x, std::int64_t y,
                                 std::int64_t z) {
    return (level << 57) | (static_cast<std::uint64_t>(x) << 38) |
           (static_cast<std::uint64_t>(y) << 19) | static_cast<std::uint64_t>(z);
}

struct GridLevel {
    double cell = 0.0; // width, m
    double r_max = 0.0;
    std::uint32_t count = 0;
    bool dense = false;
    std::int64_t dims[3] = {0, 0, 0}; // cells along each axis (hashed: the key's range)
    std::uint32_t first_cell = 0;     // dense: number of its first cell
};

// Fibonacci hashing: the top bits of the key times 2^64 / golden ratio.
inline std::size_t table_slot(std::uint64_t key, int shift) {
    return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ULL) >> shift);
}

} // namespace

namespace {

double largest_move2(const Particles& p, const Vec3Column& from, std::size_t first,
                     std::size_t last) {
    if (p.size() != from.x.size())
        return INFINITY;
    double m = 0.0;
    for (std::size_t i = first; i != last; ++i) {
        const double dx = p.position.x[i] - from.x[i];
        const double dy = p.position.y[i] - from.y[i];
        const double dz = p.position.z[i] - from.z[i];
        m = std::max(m, dx * dx + dy * dy + dz * dz);
    }
    return m;
}

// The transpose and the first particles of a list whose rows are filled.
void finish_pairs(PairList& pairs, std::size_t n) {
    const std::size_t pair_count = pairs.partner.size();
    pairs.first.resize(pair_count);
    tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
        for (std::uint32_t k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k)
            pairs.first[k] = static_cast<std::uint32_t>(i);
    });
    pairs.reverse_offset.assign(n + 1, 0);
    for (std::size_t k = 0; k < pair_count; ++k)
        ++pairs.reverse_offset[pairs.partner[k] + 1];
    for (std::size_t i = 0; i < n; ++i)
        pairs.reverse_offset[i + 1] += pairs.reverse_offset[i];
    pairs.reverse_pair.resize(pair_count);
    std::vector<std::uint32_t> cursor(pairs.reverse_offset.begin(), pairs.reverse_offset.end() - 1);
    for (std::size_t k = 0; k < pair_count; ++k)
        pairs.reverse_pair[cursor[pairs.partner[k]]++] = static_cast<std::uint32_t>(k);
}

} // namespace

Displacement2 BroadPhase::displacement2(const Particles& p, std::size_t first,
                                        std::size_t last) const {
    if (!pruning())
        return {largest_move2(p, position_at_build_, first, last), 0.0};
    if (p.size() != position_at_build_.x.size() || p.size() != position_at_prune_.x.size())
        return {INFINITY, INFINITY};
    // One pass: the positions are read once for both.
    double build = 0.0, prune = 0.0;
    for (std::size_t i = first; i != last; ++i) {
        const double x = p.position.x[i], y = p.position.y[i], z = p.position.z[i];
        const double bx = x - position_at_build_.x[i], by = y - position_at_build_.y[i],
                     bz = z - position_at_build_.z[i];
        const double px = x - position_at_prune_.x[i], py = y - position_at_prune_.y[i],
                     pz = z - position_at_prune_.z[i];
        build = std::max(build, bx * bx + by * by + bz * bz);
        prune = std::max(prune, px * px + py * py + pz * pz);
    }
    return {build, prune};
}

bool BroadPhase::needs_prune(double max_displacement2_since_prune) const {
    return pruning() && std::sqrt(max_displacement2_since_prune) > 0.5 * settings_.contact_margin;
}

void BroadPhase::prune_candidates(const Particles& p) {
    const std::size_t n = p.size();
    const double margin = settings_.contact_margin;
    pairs_.offset.assign(n + 1, 0);
    pairs_.partner.clear();
    candidate_of_.clear();
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3 x = p.position.get(i);
        for (std::uint32_t k = candidates_.offset[i]; k < candidates_.offset[i + 1]; ++k) {
            const std::uint32_t j = candidates_.partner[k];
            const double reach = p.radius[i] + p.radius[j] + margin;
            const Vec3 d = x - p.position.get(j);
            if (dot(d, d) < reach * reach) {
                pairs_.partner.push_back(j);
                candidate_of_.push_back(k);
            }
        }
        pairs_.offset[i + 1] = static_cast<std::uint32_t>(pairs_.partner.size());
    }
    finish_pairs(pairs_, n);
    position_at_prune_ = p.position;
}

void BroadPhase::prune(const Particles& p, PairContacts& pair_contacts) {
    // Both lists are subsets of the Verlet list in its order: the springs
    // follow their pairs' indices there in one merge.
    const std::vector<std::uint32_t> before = std::move(candidate_of_);
    Vec3Column shear = std::move(pair_contacts.shear);
    std::vector<double> born = std::move(pair_contacts.birth_overlap);
    std::vector<double> cap = std::move(pair_contacts.birth_cap);
    pair_contacts.shear = {};
    pair_contacts.birth_overlap = {};
    pair_contacts.birth_cap = {};
    prune_candidates(p);
    pair_contacts.resize(pairs_.size());
    std::size_t o = 0;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        while (o < before.size() && before[o] < candidate_of_[k])
            ++o;
        if (o == before.size() || before[o] != candidate_of_[k])
            continue;
        pair_contacts.shear.set(k, shear.get(o));
        if (pair_contacts.tracks_birth_overlap)
            pair_contacts.birth_overlap[k] = born[o];
        if (pair_contacts.tracks_birth_cap)
            pair_contacts.birth_cap[k] = cap[o];
    }
    ++prunes_;
}

void BroadPhase::restore(BroadPhaseState s) {
    pairs_ = std::move(s.pairs), wall_pairs_ = std::move(s.wall_pairs);
    position_at_build_ = std::move(s.position_at_build);
    wall_point_at_build_ = std::move(s.wall_point_at_build);
    wall_radius_at_build_ = std::move(s.wall_radius_at_build);
    rebuilds_ = s.rebuilds, steps_since_build_ = s.steps_since_build;
    levels_used_ = s.levels_used;
    candidates_ = std::move(s.candidates), candidate_of_ = std::move(s.candidate_of);
    position_at_prune_ = std::move(s.position_at_prune);
    prunes_ = s.prunes;
    if (pruning() && candidates_.offset.empty()) {
        candidates_ = pairs_;
        candidate_of_.resize(pairs_.size());
        for (std::size_t k = 0; k < pairs_.size(); ++k)
            candidate_of_[k] = static_cast<std::uint32_t>(k);
        position_at_prune_ = position_at_build_;
    }
}

bool BroadPhase::needs_rebuild(const Particles& p, const std::vector<WallDef>& walls,
                               double max_displacement2) const {
    if (rebuilds_ == 0 || p.size() != position_at_build_.x.size())
        return true;
    if (settings_.rebuild_every > 0 && steps_since_build_ >= settings_.rebuild_every)
        return true;
    const double half = 0.5 * settings_.skin;
    const double move = std::sqrt(max_displacement2);
    if (move > half)
        return true;
    double wall_move = 0.0;
    for (std::size_t w = 0; w < walls.size(); ++w)
        wall_move = std::max(wall_move, norm(walls[w].point - wall_point_at_build_[w]) +
                                            std::abs(walls[w].radius - wall_radius_at_build_[w]));
    return move + wall_move > settings_.skin;
}

void BroadPhase::rebuild(const Particles& p, const std::vector<WallDef>& walls,
                         PairContacts& pair_contacts, ContactColumns& wall_contacts,
                         const std::vector<std::uint64_t>* ids_of_old_lists) {
    const std::vector<std::uint64_t>* ids = ids_of_old_lists ? ids_of_old_lists : &p.id;
    const auto pair_key = [&](std::size_t k) {
        const std::uint64_t a = (*ids)[pairs_.first[k]], b = (*ids)[pairs_.partner[k]];
        return IdPairKey{std::min(a, b), std::max(a, b)};
    };
    const auto wall_key = [&](std::size_t k) {
        return IdPairKey{(*ids)[wall_pairs_.particle[k]], wall_pairs_.wall[k]};
    };
    // The keys read whichever lists are current: the old ones to save (by
    // the ids of the old storage order), the new ones to restore.
    const auto saved_pairs = save_history(pair_contacts, pair_key);
    const auto saved_walls = save_history(wall_contacts, wall_key);
    ids = &p.id;

    build_pairs(p);
    if (pruning()) {
        candidates_ = std::move(pairs_);
        prune_candidates(p);
    }
    build_wall_pairs(p, walls);

    pair_contacts.resize(pairs_.size());
    wall_contacts.resize(wall_pairs_.size());
    restore_history(pair_contacts, saved_pairs, pair_key);
    restore_history(wall_contacts, saved_walls, wall_key);

    position_at_build_ = p.position;
    wall_point_at_build_.resize(walls.size());
    wall_radius_at_build_.resize(walls.size());
    for (std::size_t w = 0; w < walls.size(); ++w) {
        wall_point_at_build_[w] = walls[w].point;
        wall_radius_at_build_[w] = walls[w].radius;
    }
    steps_since_build_ = 0;
    ++rebuilds_;
}

void BroadPhase::build_pairs(const Particles& p) {
    const std::size_t n = p.size();
    pairs_.offset.assign(n + 1, 0);
    pairs_.first.clear();
    pairs_.partner.clear();
    pairs_.reverse_offset.assign(n + 1, 0);
    pairs_.reverse_pair.clear();
    levels_used_ = 0;
    if (n == 0)
        return;
    if (settings_.grid == GridKind::single)
        build_pairs_single(p);
    else
        build_pairs_hierarchical(p);
    finish_pairs(pairs_, n);
}

void BroadPhase::build_pairs_single(const Particles& p) {
    const std::size_t n = p.size();
    const Bounds b = bounds(p);
    const Vec3 lo = b.lo, hi = b.hi;
    const double r_max = b.r_max;
    levels_used_ = 1;
    // Cells at least one cutoff wide, so neighbours lie in the 27 around a
    // particle; widened if a sparse scene would need far more cells than particles.
    double cell = 2.0 * r_max + settings_.skin;
    const Vec3 extent = hi - lo;
    const auto cells_along = [&](double e) {
        return static_cast<std::int64_t>(std::floor(e / cell)) + 1;
    };
    while (cells_along(extent.x) * cells_along(extent.y) * cells_along(extent.z) >
           static_cast<std::int64_t>(8 * n + 64))
        cell *= 1.5;
    const std::array<std::int64_t, 3> dims{cells_along(extent.x), cells_along(extent.y),
                                           cells_along(extent.z)};
    const std::size_t cell_count = static_cast<std::size_t>(dims[0] * dims[1] * dims[2]);
    const auto coord = [&](double v, double l, std::int64_t d) {
        return std::clamp<std::int64_t>(static_cast<std::int64_t>((v - l) / cell), 0, d - 1);
    };

    // Counting sort of the particles by cell; within a cell by index.
    cell_of_.resize(n);
    cell_start_.assign(cell_count + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
        const std::int64_t cx = coord(p.position.x[i], lo.x, dims[0]);
        const std::int64_t cy = coord(p.position.y[i], lo.y, dims[1]);
        const std::int64_t cz = coord(p.position.z[i], lo.z, dims[2]);
        cell_of_[i] = static_cast<std::uint32_t>((cz * dims[1] + cy) * dims[0] + cx);
        ++cell_start_[cell_of_[i] + 1];
    }
    for (std::size_t c = 0; c < cell_count; ++c)
        cell_start_[c + 1] += cell_start_[c];
    cell_particles_.resize(n);
    {
        std::vector<std::uint32_t> cursor(cell_start_.begin(), cell_start_.end() - 1);
        for (std::size_t i = 0; i < n; ++i)
            cell_particles_[cursor[cell_of_[i]]++] = static_cast<std::uint32_t>(i);
    }

    const double skin = settings_.skin;
    build_rows(
        n, pairs_.offset,
        [&](std::size_t i, std::vector<std::uint32_t>& out) {
            const std::size_t row_begin = out.size();
            const std::int64_t c = cell_of_[i];
            const std::int64_t cx = c % dims[0], cy = (c / dims[0]) % dims[1],
                               cz = c / (dims[0] * dims[1]);
            const double xi = p.position.x[i], yi = p.position.y[i], zi = p.position.z[i];
            const double ri = p.radius[i];
            for (std::int64_t z = std::max<std::int64_t>(cz - 1, 0);
                 z <= std::min(cz + 1, dims[2] - 1); ++z)
                for (std::int64_t y = std::max<std::int64_t>(cy - 1, 0);
                     y <= std::min(cy + 1, dims[1] - 1); ++y)
                    for (std::int64_t x = std::max<std::int64_t>(cx - 1, 0);
                         x <= std::min(cx + 1, dims[0] - 1); ++x) {
                        const std::size_t cc =
                            static_cast<std::size_t>((z * dims[1] + y) * dims[0] + x);
                        for (std::uint32_t k = cell_start_[cc]; k < cell_start_[cc + 1]; ++k) {
                            const std::uint32_t j = cell_particles_[k];
                            if (j <= i)
                                continue;
                            const double dx = xi - p.position.x[j], dy = yi - p.position.y[j],
                                         dz = zi - p.position.z[j];
                            const double cut = ri + p.radius[j] + skin;
                            if (dx * dx + dy * dy + dz * dz < cut * cut)
                                out.push_back(j);
                        }
                    }
            // Ascending partners: the order of a particle's contacts, and so the
            // bits of its summed force, must not depend on where the cells fell.
            std::sort(out.begin() + static_cast<std::ptrdiff_t>(row_begin), out.end());
        },
        pairs_.partner);
}

void BroadPhase::build_pairs_hierarchical(const Particles& p) {
    const std::size_t n = p.size();
    const Bounds b = bounds(p);
    const double skin = settings_.skin;

    // Level h has cells c0 2^h wide; a particle lives in the finest level
    // whose cells are at least its own cutoff 2r + skin wide. Then for any j
    // in a level h at or above i's, r_i + r_j + skin <= 2 r_max(h) + skin <=
    // c_h: the cells around i within r_i + r_max(h) + skin, at most 3 along
    // an axis, hold every partner i has in level h.
    double c0 = 2.0 * b.r_min + skin;
    const double extent = std::max({b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z});
    // Wider cells stay correct; the coordinates must fit the key.
    while (extent / c0 >= static_cast<double>(max_cell_coord))
        c0 *= 2.0;
    std::vector<GridLevel> levels{{c0}};
    while (levels.back().cell < 2.0 * b.r_max + skin)
        levels.push_back({2.0 * levels.back().cell});
    std::vector<std::uint8_t> level_of(n);
    for (std::size_t i = 0; i < n; ++i) {
        std::size_t h = 0;
        while (levels[h].cell < 2.0 * p.radius[i] + skin)
            ++h;
        level_of[i] = static_cast<std::uint8_t>(h);
        levels[h].r_max = std::max(levels[h].r_max, p.radius[i]);
        ++levels[h].count;
    }

    // A level whose cells over the whole box are not many more than its
    // particles is a dense array of cells, as the single grid is; a finer one
    // is hashed, so that it costs what its particles do, not what the box
    // does. Dense levels' cells are numbered first, then hashed cells in the
    // order of their first particle.
    const auto coord = [](double v, double lo, double cell, std::int64_t last) {
        return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor((v - lo) / cell)), 0,
                                        last);
    };
    std::uint32_t cells = 0;
    for (GridLevel& level : levels) {
        for (int a = 0; a < 3; ++a) {
            const double e = a == 0 ? b.hi.x - b.lo.x : a == 1 ? b.hi.y - b.lo.y : b.hi.z - b.lo.z;
            level.dims[a] = static_cast<std::int64_t>(std::floor(e / level.cell)) + 1;
        }
        const double dense_cells = static_cast<double>(level.dims[0]) *
                                   static_cast<double>(level.dims[1]) *
                                   static_cast<double>(level.dims[2]);
        level.dense = dense_cells <= 8.0 * level.count + 64.0;
        if (level.dense) {
            level.first_cell = cells;
            cells += static_cast<std::uint32_t>(dense_cells);
        } else {
            level.dims[0] = level.dims[1] = level.dims[2] = max_cell_coord + 1;
        }
    }
    std::size_t table_size = 16;
    while (table_size < 2 * n)
        table_size *= 2;
    const int shift = 64 - std::countr_zero(table_size);
    cell_table_.assign(table_size, empty_cell);
    cell_table_index_.resize(table_size);
    const auto cell_at = [&](std::size_t h, std::int64_t x, std::int64_t y,
                             std::int64_t z) -> std::int64_t {
        const GridLevel& level = levels[h];
        if (level.dense)
            return level.first_cell + (z * level.dims[1] + y) * level.dims[0] + x;
        const std::uint64_t key = cell_key(h, x, y, z);
        for (std::size_t s = table_slot(key, shift);; s = (s + 1) & (table_size - 1)) {
            if (cell_table_[s] == key)
                return cell_table_index_[s];
            if (cell_table_[s] == empty_cell)
                return -1;
        }
    };

    // Counting sort of the particles by cell, within a cell by index.
    cell_of_.resize(n);
    std::vector<std::uint32_t> count(cells, 0);
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t h = level_of[i];
        const GridLevel& level = levels[h];
        const std::int64_t x = coord(p.position.x[i], b.lo.x, level.cell, level.dims[0] - 1),
                           y = coord(p.position.y[i], b.lo.y, level.cell, level.dims[1] - 1),
                           z = coord(p.position.z[i], b.lo.z, level.cell, level.dims[2] - 1);
        std::int64_t c = cell_at(h, x, y, z);
        if (c < 0) {
            const std::uint64_t key = cell_key(h, x, y, z);
            std::size_t s = table_slot(key, shift);
            while (cell_table_[s] != empty_cell)
                s = (s + 1) & (table_size - 1);
            cell_table_[s] = key;
            cell_table_index_[s] = static_cast<std::uint32_t>(count.size());
            c = static_cast<std::int64_t>(count.size());
            count.push_back(0);
        }
        cell_of_[i] = static_cast<std::uint32_t>(c);
        ++count[cell_of_[i]];
    }
    levels_used_ = static_cast<std::size_t>(std::count_if(
        levels.begin(), levels.end(), [](const GridLevel& l) { return l.count > 0; }));
    cell_start_.assign(count.size() + 1, 0);
    for (std::size_t c = 0; c < count.size(); ++c)
        cell_start_[c + 1] = cell_start_[c] + count[c];
    cell_particles_.resize(n);
    {
        std::vector<std::uint32_t> cursor(cell_start_.begin(), cell_start_.end() - 1);
        for (std::size_t i = 0; i < n; ++i)
            cell_particles_[cursor[cell_of_[i]]++] = static_cast<std::uint32_t>(i);
    }

    // Each pair once, found by its particle in the finer level (in one
    // level, by the lower index), in blocks of fixed size.
    const std::size_t blocks = (n + block_size - 1) / block_size;
    std::vector<std::vector<std::array<std::uint32_t, 2>>> found(blocks);
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t blk) {
        auto& out = found[blk];
        const std::size_t end = std::min(n, (blk + 1) * block_size);
        for (std::size_t i = blk * block_size; i < end; ++i) {
            const double xi = p.position.x[i], yi = p.position.y[i], zi = p.position.z[i];
            const double ri = p.radius[i];
            for (std::size_t h = level_of[i]; h < levels.size(); ++h) {
                const GridLevel& level = levels[h];
                if (level.count == 0)
                    continue;
                const double c = level.cell;
                const double reach = ri + level.r_max + skin;
                const bool own_level = h == level_of[i];
                const std::int64_t x0 = coord(xi - reach, b.lo.x, c, level.dims[0] - 1),
                                   x1 = coord(xi + reach, b.lo.x, c, level.dims[0] - 1),
                                   y0 = coord(yi - reach, b.lo.y, c, level.dims[1] - 1),
                                   y1 = coord(yi + reach, b.lo.y, c, level.dims[1] - 1),
                                   z0 = coord(zi - reach, b.lo.z, c, level.dims[2] - 1),
                                   z1 = coord(zi + reach, b.lo.z, c, level.dims[2] - 1);
                for (std::int64_t z = z0; z <= z1; ++z)
                    for (std::int64_t y = y0; y <= y1; ++y)
                        for (std::int64_t x = x0; x <= x1; ++x) {
                            const std::int64_t cc = cell_at(h, x, y, z);
                            if (cc < 0)
                                continue;
                            for (std::uint32_t k = cell_start_[cc]; k < cell_start_[cc + 1]; ++k) {
                                const std::uint32_t j = cell_particles_[k];
                                if (own_level && j <= i)
                                    continue;
                                // The distance as the single grid takes it, from the
                                // lower index, so both grids list the same pairs.
                                const std::uint32_t lo = std::min<std::uint32_t>(i, j),
                                                    hi = std::max<std::uint32_t>(i, j);
                                const double dx = p.position.x[lo] - p.position.x[hi],
                                             dy = p.position.y[lo] - p.position.y[hi],
                                             dz = p.position.z[lo] - p.position.z[hi];
                                const double cut = p.radius[lo] + p.radius[hi] + skin;
                                if (dx * dx + dy * dy + dz * dz < cut * cut)
                                    out.push_back({lo, hi});
                            }
                        }
            }
        }
    });

    // Rows over the lower index with ascending partners, as the single grid
    // gives them.
    for (const auto& block : found)
        for (const auto& pair : block)
            ++pairs_.offset[pair[0] + 1];
    for (std::size_t i = 0; i < n; ++i)
        pairs_.offset[i + 1] += pairs_.offset[i];
    pairs_.partner.resize(pairs_.offset[n]);
    {
        std::vector<std::uint32_t> cursor(pairs_.offset.begin(), pairs_.offset.end() - 1);
        for (const auto& block : found)
            for (const auto& pair : block)
                pairs_.partner[cursor[pair[0]]++] = pair[1];
    }
    tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
        std::sort(pairs_.partner.begin() + pairs_.offset[i],
                  pairs_.partner.begin() + pairs_.offset[i + 1]);
    });
}

void BroadPhase::build_wall_pairs(const Particles& p, const std::vector<WallDef>& walls) {
    const std::size_t n = p.size();
    const double skin = settings_.skin;
    build_rows(
        n, wall_pairs_.offset,
        [&](std::size_t i, std::vector<std::uint32_t>& out) {
            const Vec3 c = p.position.get(i);
            for (std::size_t w = 0; w < walls.size(); ++w) {
                WallTouch t;
                if (wall_touch(walls[w], c, p.radius[i], skin, t) && t.gap < skin)
                    out.push_back(static_cast<std::uint32_t>(w));
            }
        },
        wall_pairs_.wall);
    wall_pairs_.particle.resize(wall_pairs_.wall.size());
    tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
        for (std::uint32_t k = wall_pairs_.offset[i]; k < wall_pairs_.offset[i + 1]; ++k)
            wall_pairs_.particle[k] = static_cast<std::uint32_t>(i);
    });
}

} // namespace crumble
