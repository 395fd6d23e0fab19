#pragma once
// Packing generators: spheres on a lattice, and spheres placed at random
// without overlap (random sequential addition) in a box or an upright
// cylinder, with radii uniform or following a power law.

#include "engine/simulation/simulation.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace crumble {

struct LatticeDef {
    std::uint32_t material = 0;
    double radius = 0.0;
    Vec3 origin;  // centre of the first sphere
    Vec3 spacing; // centre-to-centre distance along x, y, z
    std::int64_t count[3] = {0, 0, 0};
    Vec3 velocity;
    double random_speed = 0.0; // plus this speed in a random direction per sphere
    std::string name;          // "lattice[0]", for messages
};

enum class RegionKind { box, cylinder };

enum class SizeDistribution {
    uniform,   // radii uniform in [min, max]
    power_law, // N(> r) proportional to r^-D on [min, max] (a fractal distribution)
};

struct RandomPackingDef {
    std::uint32_t material = 0;
    std::int64_t count = 0;
    double radius_min = 0.0, radius_max = 0.0;
    SizeDistribution distribution = SizeDistribution::uniform;
    double fractal_dimension = 2.5; // D of the power law (crushed soils: 2.5 to 2.6)
    RegionKind region = RegionKind::box;
    Vec3 box_min, box_max; // box
    Vec3 base;             // cylinder: centre of its base; axis along z
    double cylinder_radius = 0.0, cylinder_height = 0.0;
    double gap = 0.0; // least clearance to other spheres and to the region's faces
    Vec3 velocity;
    double random_speed = 0.0;
    std::int64_t max_attempts = 1000000; // per sphere
    std::string name;
};

// The radius at quantile u in (0, 1) of the power law N(> r) ~ r^-D truncated to
// [r_min, r_max]: r_min (1 - u (1 - (r_max/r_min)^-D))^(-1/D).
double power_law_radius(double r_min, double r_max, double fractal_dimension, double u);

std::vector<ParticleDef> lattice(const LatticeDef& def, std::uint64_t seed,
                                 std::uint64_t stream_key);

// Places the spheres largest first, clear of `existing` as well as of each other.
std::vector<ParticleDef> random_packing(const RandomPackingDef& def,
                                        const std::vector<ParticleDef>& existing,
                                        std::uint64_t seed, std::uint64_t stream_key);

} // namespace crumble
