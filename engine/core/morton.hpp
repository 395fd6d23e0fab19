#pragma once
// Spatial order of the particle storage. On a neighbour rebuild the
// simulation may reorder its particles along a Morton (Z-order) curve, so
// that particles near in space are near in memory: the pair kernel's
// gathers then hit lines already in cache. The order depends only on
// positions and ids (ties), never on threads.

#include "engine/core/particles.hpp"

#include <cstdint>
#include <vector>

namespace crumble {

// from[k] = the particle that goes to storage index k: ascending Morton
// code of the position (21 bits an axis over the bounding box), then id.
std::vector<std::uint32_t> morton_order(const Particles& p);

} // namespace crumble
