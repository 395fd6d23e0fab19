#include "engine/core/integrator.hpp"

#include "kernels/lanes.hpp"

namespace crumble {

namespace {

// One component of the velocities (or spins) of particles first ... last - 1
// kicked by its forces (or moments): batches, then single lanes for the
// rest. Both do the same operations (this file is compiled without
// contraction), so a particle gets the same bits wherever a block's bounds
// put it.
void kick_component(double* velocity, const double* force, const double* inverse, double half_dt,
                    std::size_t first, std::size_t last) {
    using B = SimdDouble;
    std::size_t i = first;
    for (; i + B::size <= last; i += B::size) {
        const B a = B(half_dt) * B::load_unaligned(inverse + i);
        (B::load_unaligned(velocity + i) + a * B::load_unaligned(force + i))
            .store_unaligned(velocity + i);
    }
    for (; i < last; ++i)
        velocity[i] += half_dt * inverse[i] * force[i];
}

} // namespace

void kick(Particles& p, std::size_t first, std::size_t last, double dt) {
    const double half_dt = 0.5 * dt;
    const double* inv_mass = p.inv_mass.data();
    kick_component(p.velocity.x.data(), p.force.x.data(), inv_mass, half_dt, first, last);
    kick_component(p.velocity.y.data(), p.force.y.data(), inv_mass, half_dt, first, last);
    kick_component(p.velocity.z.data(), p.force.z.data(), inv_mass, half_dt, first, last);
    if (p.has_spin()) {
        const double* inv_inertia = p.inv_inertia.data();
        kick_component(p.spin.x.data(), p.torque.x.data(), inv_inertia, half_dt, first, last);
        kick_component(p.spin.y.data(), p.torque.y.data(), inv_inertia, half_dt, first, last);
        kick_component(p.spin.z.data(), p.torque.z.data(), inv_inertia, half_dt, first, last);
    }
}

} // namespace crumble
