#pragma once
// Packing generators: spheres on a lattice, and spheres placed at random
// without overlap (random sequential addition) in a box or an upright cylinder.

#include "engine/simulation.hpp"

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

struct RandomPackingDef {
    std::uint32_t material = 0;
    std::int64_t count = 0;
    double radius_min = 0.0, radius_max = 0.0; // radii uniform in [min, max]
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

std::vector<ParticleDef> lattice(const LatticeDef& def, std::uint64_t seed,
                                 std::uint64_t stream_key);

// Places the spheres largest first, clear of `existing` as well as of each other.
std::vector<ParticleDef> random_packing(const RandomPackingDef& def,
                                        const std::vector<ParticleDef>& existing,
                                        std::uint64_t seed, std::uint64_t stream_key);

} // namespace crumble
