#include "engine/forces.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <cmath>

namespace crumble {

namespace {

constexpr std::size_t grain = 1024;

struct PointVelocity {
    Vec3 mid, end;
};

// Velocity of the material point at `arm` from particle i's centre: at
// mid-step (what the integrator holds during the force stages) and predicted
// at the end of the step from the last step's force and moment.
inline PointVelocity point_velocity(const Particles& p, std::size_t i, Vec3 arm, double half_dt) {
    const Vec3 v = p.velocity.get(i);
    const Vec3 v_end = v + half_dt * p.inv_mass[i] * p.force.get(i);
    if (!p.has_spin())
        return {v, v_end};
    const Vec3 w = p.spin.get(i);
    const Vec3 w_end = w + half_dt * p.inv_inertia[i] * p.torque.get(i);
    return {v + cross(w, arm), v_end + cross(w_end, arm)};
}

// Two fixed particles (inverse masses 0) have no reduced mass to damp.
inline double reduced_mass(double inv_a, double inv_b) {
    const double sum = inv_a + inv_b;
    return sum > 0.0 ? 1.0 / sum : 0.0;
}

inline void clear_contact(ContactColumns& c, std::size_t k) {
    c.overlap[k] = 0.0;
    c.force.set(k, {});
    c.shear.set(k, {});
}

} // namespace

void compute_pair_forces(const Particles& p, const MaterialTable& materials, const PairList& pairs,
                         ContactColumns& c, double dt) {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, pairs.size(), grain),
        [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                const std::size_t i = pairs.first[k], j = pairs.partner[k];
                const Vec3 d = p.position.get(i) - p.position.get(j);
                const double ri = p.radius[i], rj = p.radius[j];
                const double reach = ri + rj;
                const double dist2 = dot(d, d);
                if (dist2 >= reach * reach || dist2 == 0.0) {
                    clear_contact(c, k);
                    if (c.tracks_birth_overlap)
                        c.birth_overlap[k] = 0.0;
                    continue;
                }
                const double dist = std::sqrt(dist2);
                const Vec3 n = (1.0 / dist) * d;
                const double overlap = reach - dist;
                // Fragments born overlapping push only against approach beyond the
                // closest they have been since birth; the rest of the overlap is inert.
                double elastic_overlap = overlap;
                if (c.tracks_birth_overlap && c.birth_overlap[k] > 0.0) {
                    c.birth_overlap[k] = std::min(c.birth_overlap[k], overlap);
                    elastic_overlap = overlap - c.birth_overlap[k];
                }
                const PointVelocity vi = point_velocity(p, i, -(ri - 0.5 * overlap) * n, 0.5 * dt);
                const PointVelocity vj = point_velocity(p, j, (rj - 0.5 * overlap) * n, 0.5 * dt);
                Vec3 force{};
                if (elastic_overlap > 0.0) {
                    const ContactState s{n,
                                         elastic_overlap,
                                         ri * rj / reach,
                                         reduced_mass(p.inv_mass[i], p.inv_mass[j]),
                                         vi.mid - vj.mid,
                                         vi.end - vj.end};
                    Vec3 shear = c.shear.get(k);
                    force =
                        hertz_mindlin(materials.pair(p.material[i], p.material[j]), s, shear, dt)
                            .force;
                    c.shear.set(k, shear);
                }
                c.force.set(k, force);
                c.normal.set(k, n);
                c.overlap[k] = overlap;
            }
        });
}

void compute_wall_forces(const Particles& p, const MaterialTable& materials,
                         const std::vector<WallDef>& walls, const WallPairList& wall_pairs,
                         ContactColumns& c, double dt, std::vector<WallLoad>& wall_load) {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, wall_pairs.size(), grain),
        [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                const std::size_t i = wall_pairs.particle[k];
                const WallDef& w = walls[wall_pairs.wall[k]];
                WallTouch t;
                if (!wall_touch(w, p.position.get(i), p.radius[i], 0.0, t) || t.gap >= 0.0) {
                    clear_contact(c, k);
                    continue;
                }
                const double overlap = -t.gap;
                const double r_i = p.radius[i];
                const PointVelocity vi =
                    point_velocity(p, i, -(r_i - 0.5 * overlap) * t.normal, 0.5 * dt);
                const ContactState s{
                    t.normal, overlap, r_i, p.mass[i], vi.mid - w.velocity, vi.end - w.velocity};
                Vec3 shear = c.shear.get(k);
                const ContactForce f =
                    hertz_mindlin(materials.pair(p.material[i], w.material), s, shear, dt);
                c.shear.set(k, shear);
                c.force.set(k, f.force);
                c.normal.set(k, t.normal);
                c.overlap[k] = overlap;
            }
        });

    // Fixed-size chunks combined in a fixed order: the same bits at any thread count.
    using Sums = std::vector<WallLoad>;
    wall_load = tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, wall_pairs.size(), grain), Sums(walls.size()),
        [&](const tbb::blocked_range<std::size_t>& r, Sums sums) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                WallLoad& load = sums[wall_pairs.wall[k]];
                load.force -= c.force.get(k);
                load.normal_load += dot(c.force.get(k), c.normal.get(k));
                if (c.overlap[k] > 0.0) {
                    const std::size_t i = wall_pairs.particle[k];
                    const double e_star =
                        materials.pair(p.material[i], walls[wall_pairs.wall[k]].material).e_star;
                    load.stiffness += 2.0 * e_star * std::sqrt(p.radius[i] * c.overlap[k]);
                }
            }
            return sums;
        },
        [](Sums a, const Sums& b) {
            for (std::size_t w = 0; w < a.size(); ++w) {
                a[w].force += b[w].force;
                a[w].normal_load += b[w].normal_load;
                a[w].stiffness += b[w].stiffness;
            }
            return a;
        });
}

void sum_particle_forces(Particles& p, const MaterialTable& materials, const PairList& pairs,
                         const ContactColumns& pc, const WallPairList& wall_pairs,
                         const ContactColumns& wc, Vec3 gravity, BoundaryContacts membrane) {
    const bool spin = p.has_spin();
    const bool local = materials.any_local_damping();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, p.size(), grain), [&](const tbb::
                                                                                   blocked_range<
                                                                                       std::size_t>&
                                                                                       r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            Vec3 f = p.mass[i] * gravity;
            Vec3 t{};
            const double ri = p.radius[i];
            // Moment of a contact force about the centre: the contact point
            // lies at (R - overlap/2) from the centre, against the normal.
            for (std::uint32_t k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k) {
                const Vec3 fk = pc.force.get(k);
                f += fk;
                if (spin)
                    t -= (ri - 0.5 * pc.overlap[k]) * cross(pc.normal.get(k), fk);
            }
            for (std::uint32_t r2 = pairs.reverse_offset[i]; r2 < pairs.reverse_offset[i + 1];
                 ++r2) {
                const std::uint32_t k = pairs.reverse_pair[r2];
                const Vec3 fk = pc.force.get(k);
                f -= fk;
                if (spin)
                    t -= (ri - 0.5 * pc.overlap[k]) * cross(pc.normal.get(k), fk);
            }
            for (std::uint32_t k = wall_pairs.offset[i]; k < wall_pairs.offset[i + 1]; ++k) {
                const Vec3 fk = wc.force.get(k);
                f += fk;
                if (spin)
                    t -= (ri - 0.5 * wc.overlap[k]) * cross(wc.normal.get(k), fk);
            }
            // Membrane contacts are frictionless: their forces pass through the centre.
            if (membrane.pairs)
                for (std::uint32_t k = membrane.pairs->offset[i]; k < membrane.pairs->offset[i + 1];
                     ++k)
                    f += membrane.contacts->force.get(k);
            if (local) {
                // PFC local damping: each component loses alpha |F| against its velocity.
                const double a = materials.local_damping(p.material[i]);
                const auto damp = [a](double force, double velocity) {
                    return force - a * std::abs(force) * ((velocity > 0.0) - (velocity < 0.0));
                };
                f = {damp(f.x, p.velocity.x[i]), damp(f.y, p.velocity.y[i]),
                     damp(f.z, p.velocity.z[i])};
                if (spin)
                    t = {damp(t.x, p.spin.x[i]), damp(t.y, p.spin.y[i]), damp(t.z, p.spin.z[i])};
            }
            p.force.set(i, f);
            if (spin)
                p.torque.set(i, t);
        }
    });
}

} // namespace crumble
