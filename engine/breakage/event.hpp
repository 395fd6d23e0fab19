#pragma once
// One particle split in two: the record every breakage leaves, enough to
// rebuild the whole genealogy of every fragment without reading any frame.

#include "kernels/vec3.hpp"

#include <cstdint>

namespace crumble {

// What a particle's strength is compared with (breakage.criterion): the
// index of its criterion in BreakageCriteria (engine/breakage/criteria.hpp),
// as trajectories store it.
enum class BreakageCriterion : std::uint32_t { octahedral_shear = 0, max_contact_force = 1 };

struct BreakageEvent {
    double time = 0.0;        // s
    std::uint64_t parent = 0; // id of the particle that broke
    std::uint64_t children[2] = {0, 0};
    double measure = 0.0;         // the criterion's measure at breakage, Pa
                                  // (q, or the largest contact force over d^2)
    double strength = 0.0;        // the parent's strength, Pa
    Vec3 position;                // the parent's centre
    std::uint32_t generation = 0; // of the children (1 for fragments of an original grain)
    BreakageCriterion criterion = BreakageCriterion::octahedral_shear;
};

} // namespace crumble
