#include "engine/integrator.hpp"

namespace crumble {

namespace {

void half_kick(Particles& p, std::size_t first, std::size_t last, double half_dt) {
    for (std::size_t i = first; i != last; ++i) {
        const double a = half_dt * p.inv_mass[i];
        p.velocity.x[i] += a * p.force.x[i];
        p.velocity.y[i] += a * p.force.y[i];
        p.velocity.z[i] += a * p.force.z[i];
    }
    if (p.has_spin()) {
        for (std::size_t i = first; i != last; ++i) {
            const double a = half_dt * p.inv_inertia[i];
            p.spin.x[i] += a * p.torque.x[i];
            p.spin.y[i] += a * p.torque.y[i];
            p.spin.z[i] += a * p.torque.z[i];
        }
    }
}

} // namespace

void kick_and_drift(Particles& p, std::size_t first, std::size_t last, double dt) {
    half_kick(p, first, last, 0.5 * dt);
    for (std::size_t i = first; i != last; ++i) {
        p.position.x[i] += dt * p.velocity.x[i];
        p.position.y[i] += dt * p.velocity.y[i];
        p.position.z[i] += dt * p.velocity.z[i];
    }
}

void kick(Particles& p, std::size_t first, std::size_t last, double dt) {
    half_kick(p, first, last, 0.5 * dt);
}

void kick_and_drift(const ParticleBlocks& blocks, Particles& p, double dt) {
    blocks.for_each(
        p.size(), [&](std::size_t first, std::size_t last) { kick_and_drift(p, first, last, dt); });
}

} // namespace crumble
