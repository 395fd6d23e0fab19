#include "engine/integrator.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace crumble {

namespace {

void half_kick(Particles& p, const tbb::blocked_range<std::size_t>& r, double half_dt) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const double a = half_dt * p.inv_mass[i];
        p.velocity.x[i] += a * p.force.x[i];
        p.velocity.y[i] += a * p.force.y[i];
        p.velocity.z[i] += a * p.force.z[i];
    }
    if (p.has_spin()) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const double a = half_dt * p.inv_inertia[i];
            p.spin.x[i] += a * p.torque.x[i];
            p.spin.y[i] += a * p.torque.y[i];
            p.spin.z[i] += a * p.torque.z[i];
        }
    }
}

} // namespace

void kick_and_drift(Particles& p, double dt) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size(), 2048),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          half_kick(p, r, 0.5 * dt);
                          for (std::size_t i = r.begin(); i != r.end(); ++i) {
                              p.position.x[i] += dt * p.velocity.x[i];
                              p.position.y[i] += dt * p.velocity.y[i];
                              p.position.z[i] += dt * p.velocity.z[i];
                          }
                      });
}

void kick(Particles& p, double dt) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size(), 2048),
                      [&](const tbb::blocked_range<std::size_t>& r) { half_kick(p, r, 0.5 * dt); });
}

} // namespace crumble
