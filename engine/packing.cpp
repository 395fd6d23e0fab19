#include "engine/packing.hpp"

#include "engine/errors.hpp"
#include "engine/random.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <unordered_map>

namespace crumble {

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

// A sparse grid of placed spheres for overlap queries.
class PlacementGrid {
public:
    explicit PlacementGrid(double cell) : cell_(cell) {}

    void insert(Vec3 c, double r) {
        spheres_.push_back({c, r});
        cells_[key(c)].push_back(static_cast<std::uint32_t>(spheres_.size() - 1));
    }

    // True when a sphere at c of radius r keeps `gap` from everything placed.
    // Spheres larger than a cell are found because the cell is the largest diameter.
    bool clear(Vec3 c, double r, double gap) const {
        const auto [cx, cy, cz] = coords(c);
        for (std::int64_t z = cz - 1; z <= cz + 1; ++z)
            for (std::int64_t y = cy - 1; y <= cy + 1; ++y)
                for (std::int64_t x = cx - 1; x <= cx + 1; ++x) {
                    auto it = cells_.find(pack(x, y, z));
                    if (it == cells_.end())
                        continue;
                    for (std::uint32_t s : it->second) {
                        const double reach = spheres_[s].r + r + gap;
                        const Vec3 d = spheres_[s].c - c;
                        if (dot(d, d) < reach * reach)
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
    std::array<std::int64_t, 3> coords(Vec3 c) const {
        return {static_cast<std::int64_t>(std::floor(c.x / cell_)),
                static_cast<std::int64_t>(std::floor(c.y / cell_)),
                static_cast<std::int64_t>(std::floor(c.z / cell_))};
    }
    static std::uint64_t pack(std::int64_t x, std::int64_t y, std::int64_t z) {
        const auto u = [](std::int64_t v) {
            return static_cast<std::uint64_t>(v + (1 << 20)) & 0x1fffff;
        };
        return (u(x) << 42) | (u(y) << 21) | u(z);
    }
    std::uint64_t key(Vec3 c) const {
        const auto [x, y, z] = coords(c);
        return pack(x, y, z);
    }

    double cell_;
    std::vector<Placed> spheres_;
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

} // namespace

std::vector<ParticleDef> random_packing(const RandomPackingDef& def,
                                        const std::vector<ParticleDef>& existing,
                                        std::uint64_t seed, std::uint64_t stream_key) {
    const std::uint64_t base_key = stream_key << 40;
    std::vector<double> radii(static_cast<std::size_t>(def.count));
    for (std::size_t k = 0; k < radii.size(); ++k)
        radii[k] = def.radius_min +
                   (def.radius_max - def.radius_min) *
                       random_uniform(seed, RandomStream::packing_radius, base_key + k, 0);
    std::sort(radii.begin(), radii.end(), std::greater<>());

    double largest = def.radius_max;
    for (const ParticleDef& p : existing)
        largest = std::max(largest, p.radius);
    PlacementGrid grid(2.0 * largest + def.gap);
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
                std::to_string(r) + " m) after " + std::to_string(def.max_attempts) +
                " attempts (solid fraction so far " + std::to_string(solid / region_volume) + ")");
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
