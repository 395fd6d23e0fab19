#pragma once
// Counter-based random numbers: every draw is a pure function of (seed,
// stream, key, counter), so a result never depends on thread count or on the
// order in which particles are stored or visited. Every stream id the
// project uses is listed here, so no two uses share one by accident.

#include <cmath>
#include <cstdint>
#include <numbers>

#include "kernels/vec3.hpp"

namespace crumble {

enum class RandomStream : std::uint64_t {
    lattice_velocity = 1,
    packing_position = 2,
    packing_radius = 3,
    packing_velocity = 4,
    strength = 5, // keyed by particle id: a grain's strength never depends on who broke first
};

// SplitMix64 finaliser: a bijective mix with full avalanche.
constexpr std::uint64_t mix64(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

constexpr std::uint64_t random_bits(std::uint64_t seed, RandomStream stream, std::uint64_t key,
                                    std::uint64_t counter) {
    std::uint64_t h = mix64(seed + 0x9e3779b97f4a7c15ULL);
    h = mix64(h ^ static_cast<std::uint64_t>(stream));
    h = mix64(h ^ key);
    return mix64(h ^ counter);
}

// Uniform in the open interval (0, 1): never exactly 0 or 1.
constexpr double random_uniform(std::uint64_t seed, RandomStream stream, std::uint64_t key,
                                std::uint64_t counter) {
    return (static_cast<double>(random_bits(seed, stream, key, counter) >> 11) + 0.5) * 0x1.0p-53;
}

// A unit vector uniform on the sphere, from two draws.
inline Vec3 random_direction(std::uint64_t seed, RandomStream stream, std::uint64_t key) {
    const double z = 2.0 * random_uniform(seed, stream, key, 0) - 1.0;
    const double phi = 2.0 * std::numbers::pi * random_uniform(seed, stream, key, 1);
    const double s = std::sqrt(1.0 - z * z);
    return {s * std::cos(phi), s * std::sin(phi), z};
}

} // namespace crumble
