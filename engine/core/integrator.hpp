#pragma once
// Velocity Verlet for translation and rotation of spheres: a half kick and a
// drift before the forces, a half kick after. Forces that depend on velocity
// (damping, the tangential spring increment) see the half-step velocity.
// The first half kick and the drift run in one pass with the packing of the
// pair stage's partner records (kick_drift_and_pack, engine/core/forces.hpp).

#include "engine/core/particles.hpp"

namespace crumble {

// The second half kick of particles first ... last - 1 (a block).
void kick(Particles& p, std::size_t first, std::size_t last, double dt);

} // namespace crumble
