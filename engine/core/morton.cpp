#include "engine/core/morton.hpp"

#include <algorithm>
#include <cmath>

namespace crumble {

namespace {

// The 21 low bits of v, spread to every third bit.
std::uint64_t spread_bits(std::uint64_t v) {
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
}

} // namespace

std::vector<std::uint32_t> morton_order(const Particles& p) {
    const std::size_t n = p.size();
    Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (std::size_t i = 0; i < n; ++i) {
        lo = {std::min(lo.x, p.position.x[i]), std::min(lo.y, p.position.y[i]),
              std::min(lo.z, p.position.z[i])};
        hi = {std::max(hi.x, p.position.x[i]), std::max(hi.y, p.position.y[i]),
              std::max(hi.z, p.position.z[i])};
    }
    // One scale for all axes keeps the curve's cells cubes.
    const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-300});
    const double scale = static_cast<double>((1u << 21) - 1) / extent;
    const auto cell = [&](double v, double l) {
        return static_cast<std::uint64_t>(std::clamp((v - l) * scale, 0.0, 2097151.0));
    };
    struct Key {
        std::uint64_t code, id;
        std::uint32_t index;
    };
    std::vector<Key> keys(n);
    for (std::size_t i = 0; i < n; ++i)
        keys[i] = {spread_bits(cell(p.position.x[i], lo.x)) |
                       spread_bits(cell(p.position.y[i], lo.y)) << 1 |
                       spread_bits(cell(p.position.z[i], lo.z)) << 2,
                   p.id[i], static_cast<std::uint32_t>(i)};
    std::sort(keys.begin(), keys.end(), [](const Key& a, const Key& b) {
        return a.code != b.code ? a.code < b.code : a.id < b.id;
    });
    std::vector<std::uint32_t> from(n);
    for (std::size_t k = 0; k < n; ++k)
        from[k] = keys[k].index;
    return from;
}

} // namespace crumble
