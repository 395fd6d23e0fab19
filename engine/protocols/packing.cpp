#include "engine/protocols/packing.hpp"

#include "engine/core/errors.hpp"
#include "engine/core/random.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <unordered_map>

namespace crumble {

double power_law_radius(double r_min, double r_max, double fractal_dimension, double u) {
    const double tail = std::pow(r_max / r_min, -fractal_dimension);
    return std::min(r_max, r_min * std::pow(1.0 - u * (1.0 - tail), -1.0 / fractal_dimension));
}

std::vector<ParticleDef> lattice(const LatticeDef& def, std::uint64_t seed,
                                 std::uint64_t stream_key) {
    std::vector<ParticleDef> out;
    std::uint64_t n = 0;
    for (std::int64_t k = 0; k < def.count[2]; ++k)
        for (std::int64_t j = 0; j < def.count[1]; ++j)
            for (std::int64_t i = 0; i < def.count[0]; ++i, ++n) {
                ParticleDef p;
                p.material = def.material;
                p.radius = def.radius;
                p.position = def.origin + Vec3{static_cast<double>(i) * def.spacing.x,
                                               static_cast<double>(j) * def.spacing.y,
                                               static_cast<double>(k) * def.spacing.z};
                p.velocity = def.velocity;
                if (def.random_speed > 0.0)
                    p.velocity +=
                        def.random_speed * random_direction(seed, RandomStream::lattice_velocity,
                                                            (stream_key << 40) + n);
                p.origin = def.name + " sphere " + std::to_string(n);
                out.push_back(p);
            }
    return out;
}

namespace {

// Sparse grids of placed spheres for overlap queries, one level per size
// (cells doubling in width), so that a small sphere tried among large ones
// scans a few cells of each level rather than every small sphere near it:
// the same hierarchy as the broad phase's (engine/core/broad_phase.hpp).
class PlacementGrid {
public:
    // `smallest` and `largest`: the radii the grid will hold.
    PlacementGrid(double smallest, double largest, double gap) {
        level_cell_.push_back(2.0 * smallest + gap);
        while (level_cell_.back() < 2.0 * largest + gap)
            level_cell_.push_back(2.0 * level_cell_.back());
        levels_.resize(level_cell_.size());
    }

    void insert(Vec3 c, double r) {
        spheres_.push_back({c, r});
        std::size_t h = 0;
        while (h + 1 < level_cell_.size() && level_cell_[h] < 2.0 * r)
            ++h;
        Level& level = levels_[h];
        level.r_max = std::max(level.r_max, r);
        const auto [x, y, z] = coords(c, level_cell_[h]);
        level.cells[pack(x, y, z)].push_back(static_cast<std::uint32_t>(spheres_.size() - 1));
    }

    // True when a sphere at c of radius r keeps `gap` from everything placed.
    bool clear(Vec3 c, double r, double gap) const {
        for (std::size_t h = 0; h < levels_.size(); ++h) {
            const Level& level = levels_[h];
            if (level.cells.empty())
                continue;
            const double reach = r + level.r_max + gap;
            const auto [x0, y0, z0] = coords(c - Vec3{reach, reach, reach}, level_cell_[h]);
            const auto [x1, y1, z1] = coords(c + Vec3{reach, reach, reach}, level_cell_[h]);
            // A sphere far larger than this level's cells spans more cells
            // than the level holds (1e27 for a 1 m sphere among 1 nm ones):
            // then its occupied cells are fewer to scan.
            const double spanned = static_cast<double>(x1 - x0 + 1) *
                                   static_cast<double>(y1 - y0 + 1) *
                                   static_cast<double>(z1 - z0 + 1);
            if (spanned > static_cast<double>(level.cells.size())) {
                for (const auto& [key, members] : level.cells)
                    if (!clear_of(members, c, r, gap))
                        return false;
                continue;
            }
            for (std::int64_t z = z0; z <= z1; ++z)
                for (std::int64_t y = y0; y <= y1; ++y)
                    for (std::int64_t x = x0; x <= x1; ++x) {
                        auto it = level.cells.find(pack(x, y, z));
                        if (it != level.cells.end() && !clear_of(it->second, c, r, gap))
                            return false;
                    }
        }
        return true;
    }

private:
    struct Placed {
        Vec3 c;
        double r;
    };
    struct Level {
        double r_max = 0.0;
        std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells;
    };
    bool clear_of(const std::vector<std::uint32_t>& members, Vec3 c, double r, double gap) const {
        for (std::uint32_t s : members) {
            const double keep = spheres_[s].r + r + gap;
            const Vec3 d = spheres_[s].c - c;
            if (dot(d, d) < keep * keep)
                return false;
        }
        return true;
    }
    // Cell coordinates, held within +-2^52 so that the conversion is defined
    // however far a sphere lies from the origin in cells (1e300 m boxes,
    // 1e-300 m spheres): the cells hash into 21 bits anyway, and a sphere's
    // distance test, not its cell, decides whether it overlaps.
    static std::array<std::int64_t, 3> coords(Vec3 c, double cell) {
        const auto index = [cell](double x) {
            constexpr double limit = 4503599627370496.0; // 2^52
            const double i = std::floor(x / cell);
            return static_cast<std::int64_t>(i > -limit ? (i < limit ? i : limit) : -limit);
        };
        return {index(c.x), index(c.y), index(c.z)};
    }
    static std::uint64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
        const auto u = [](std::int64_t v) {
            return static_cast<std::uint64_t>(v + (1 << 20)) & 0x1fffff;
        };
        return (u(x) << 42) | (u(y) << 21) | u(z);
    }

    std::vector<double> level_cell_;
    std::vector<Level> levels_;
    std::vector<Placed> spheres_;
};

} // namespace

std::vector<ParticleDef> random_packing(const RandomPackingDef& def,
                                        const std::vector<ParticleDef>& existing,
                                        std::uint64_t seed, std::uint64_t stream_key) {
    const std::uint64_t base_key = stream_key << 40;
    std::vector<double> radii(static_cast<std::size_t>(def.count));
    for (std::size_t k = 0; k < radii.size(); ++k) {
        const double u = random_uniform(seed, RandomStream::packing_radius, base_key + k, 0);
        radii[k] = def.distribution == SizeDistribution::uniform
                       ? def.radius_min + (def.radius_max - def.radius_min) * u
                       : power_law_radius(def.radius_min, def.radius_max, def.fractal_dimension, u);
    }
    std::sort(radii.begin(), radii.end(), std::greater<>());

    double smallest = def.radius_min, largest = def.radius_max;
    for (const ParticleDef& p : existing) {
        smallest = std::min(smallest, p.radius);
        largest = std::max(largest, p.radius);
    }
    PlacementGrid grid(smallest, largest, def.gap);
    for (const ParticleDef& p : existing)
        grid.insert(p.position, p.radius);

    std::vector<ParticleDef> out;
    double solid = 0.0;
    for (std::size_t k = 0; k < radii.size(); ++k) {
        const double r = radii[k];
        const double keep = r + def.gap;
        bool placed = false;
        Vec3 c;
        for (std::int64_t attempt = 0; attempt < def.max_attempts && !placed; ++attempt) {
            const std::uint64_t key = base_key + k;
            const std::uint64_t counter = static_cast<std::uint64_t>(attempt) * 3;
            const auto u = [&](std::uint64_t m) {
                return random_uniform(seed, RandomStream::packing_position, key, counter + m);
            };
            if (def.region == RegionKind::box) {
                const Vec3 lo = def.box_min + Vec3{keep, keep, keep};
                const Vec3 hi = def.box_max - Vec3{keep, keep, keep};
                if (lo.x > hi.x || lo.y > hi.y || lo.z > hi.z)
                    break;
                c = {lo.x + (hi.x - lo.x) * u(0), lo.y + (hi.y - lo.y) * u(1),
                     lo.z + (hi.z - lo.z) * u(2)};
            } else {
                const double reach = def.cylinder_radius - keep;
                const double h = def.cylinder_height - 2.0 * keep;
                if (reach < 0.0 || h < 0.0)
                    break;
                // Uniform over the disc: radius from the square root of a uniform draw.
                const double rr = reach * std::sqrt(u(0));
                const double phi = 2.0 * std::numbers::pi * u(1);
                c = def.base + Vec3{rr * std::cos(phi), rr * std::sin(phi), keep + h * u(2)};
            }
            placed = grid.clear(c, r, def.gap);
        }
        if (!placed) {
            const double region_volume = def.region == RegionKind::box
                                             ? (def.box_max.x - def.box_min.x) *
                                                   (def.box_max.y - def.box_min.y) *
                                                   (def.box_max.z - def.box_min.z)
                                             : std::numbers::pi * def.cylinder_radius *
                                                   def.cylinder_radius * def.cylinder_height;
            throw InputError(
                def.name + ": placed " + std::to_string(k) + " of " + std::to_string(def.count) +
                " spheres; no room for sphere " + std::to_string(k) + " (radius " +
                number_text(r, 4) + " m) after " + std::to_string(def.max_attempts) +
                " attempts (solid fraction so far " + number_text(solid / region_volume, 3) + ")");
        }
        grid.insert(c, r);
        solid += 4.0 / 3.0 * std::numbers::pi * r * r * r;
        ParticleDef p;
        p.material = def.material;
        p.radius = r;
        p.position = c;
        p.velocity = def.velocity;
        if (def.random_speed > 0.0)
            p.velocity += def.random_speed *
                          random_direction(seed, RandomStream::packing_velocity, base_key + k);
        p.origin = def.name + " sphere " + std::to_string(k);
        out.push_back(p);
    }
    return out;
}

} // namespace crumble
