#pragma once
// Packings from other codes: CSV with a header naming at least x,y,z,radius
// (or diameter; optionally vx,vy,vz, wx,wy,wz, density, strength, and the
// other columns of `crumble replay FILE export`, which are not read), and
// LAMMPS/LIGGGHTS data files of atom style sphere (Atoms rows "id type
// diameter density x y z", an optional Velocities section "id vx vy vz wx wy
// wz"); and a frame of a crumble trajectory, to start a new scene from it.

#include "engine/simulation/simulation.hpp"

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
// Frame `frame` of a trajectory (the last when empty): positions, radii, and
// the velocities, spins and strengths it records.
ParticleFile read_trajectory_particles(const std::filesystem::path& path,
                                       std::optional<std::size_t> frame);

} // namespace crumble
