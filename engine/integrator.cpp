#include "engine/integrator.hpp"

namespace crumble {

void kick(Particles& p, std::size_t first, std::size_t last, double dt) {
    const double half_dt = 0.5 * dt;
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

} // namespace crumble
