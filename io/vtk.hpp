#pragma once
// VTK XML PolyData (.vtp) of one frame, and the .pvd collection of a range:
// what ParaView opens. Points are the particle centres (one vertex cell
// each) with radius, id, parent, generation and every recorded column as
// point arrays; glyph them with spheres scaled by "radius".

#include "io/trajectory.hpp"

#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace crumble {

void write_vtp(std::ostream& out, const Frame& frame, const FrameFields& fields);

// `datasets`: (time, file name relative to the .pvd) per frame.
void write_pvd(std::ostream& out, const std::vector<std::pair<double, std::string>>& datasets);

} // namespace crumble
