#pragma once
// Packings from other codes: CSV with a header naming at least x,y,z,radius
// (or diameter; optionally vx,vy,vz, wx,wy,wz, density), and LAMMPS/LIGGGHTS
// data files of atom style sphere (Atoms rows "id type diameter density x y
// z", an optional Velocities section "id vx vy vz wx wy wz").

#include "engine/simulation.hpp"

#include <filesystem>
#include <optional>
#include <vector>

namespace crumble {

struct Box {
    Vec3 lo, hi;
};

struct ParticleFile {
    std::vector<ParticleDef> particles; // material left at 0 for the caller to set
    std::optional<Box> box;             // LAMMPS xlo xhi ... lines
};

ParticleFile read_csv_particles(const std::filesystem::path& path);
ParticleFile read_lammps_particles(const std::filesystem::path& path);

} // namespace crumble
