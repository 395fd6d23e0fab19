#pragma once
// VTK XML PolyData (.vtp) and the .pvd collection of a range: what ParaView
// opens. Each frame gives up to four datasets, the parts of the collection:
// - particles: the centres (one vertex cell each) with radius, id, parent
//   (-1 for an original grain), generation and every recorded column as
//   point arrays; glyph them with spheres scaled by "radius";
// - contacts (when recorded): one line cell per touching pair, between the
//   two centres, with the contact's forces as cell data (force chains);
// - walls (when recorded): planes as quads spanning the particles,
//   cylinders as tessellated mantles;
// - membrane (when recorded): its triangle mesh.
// Arrays are written as raw little-endian binary appended data (header_type
// UInt64), or as ASCII text on request.

#include "io/trajectory.hpp"

#include <ostream>
#include <string>
#include <vector>

namespace crumble {

enum class VtkEncoding { binary, ascii };

void write_particles_vtp(std::ostream& out, const Frame& frame, const FrameFields& fields,
                         VtkEncoding encoding);
void write_contacts_vtp(std::ostream& out, const Frame& frame, VtkEncoding encoding);
void write_walls_vtp(std::ostream& out, const Frame& frame, VtkEncoding encoding);
void write_membrane_vtp(std::ostream& out, const Frame& frame, VtkEncoding encoding);

struct PvdDataSet {
    double time = 0.0;
    int part = 0;     // 0 particles, 1 contacts, 2 walls, 3 membrane
    std::string name; // the part's name, shown as the block's name
    std::string file; // relative to the .pvd
};

void write_pvd(std::ostream& out, const std::vector<PvdDataSet>& datasets);

} // namespace crumble
