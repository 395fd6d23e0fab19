#pragma once
// One particle split in two: the record every breakage leaves, enough to
// rebuild the whole genealogy of every fragment without reading any frame.

#include "kernels/vec3.hpp"

#include <cstdint>

namespace crumble {

struct BreakageEvent {
    double time = 0.0;        // s
    std::uint64_t parent = 0; // id of the particle that broke
    std::uint64_t children[2] = {0, 0};
    double q = 0.0;               // octahedral shear stress at breakage, Pa
    double strength = 0.0;        // the parent's strength, Pa
    Vec3 position;                // the parent's centre
    std::uint32_t generation = 0; // of the children (1 for fragments of an original grain)
};

} // namespace crumble
