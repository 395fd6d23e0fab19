#include "engine/simulation/stability.hpp"

#include "engine/simulation/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace crumble {

namespace {

std::string fmt(double v) {
    std::ostringstream s;
    s.precision(4);
    s << v;
    return s.str();
}

std::string percent(double ratio) {
    return fmt(ratio * 100.0) + " %";
}

[[noreturn]] void fail(const Simulation& sim, InstabilityKind kind, std::uint64_t particle,
                       double value, double limit, const std::string& what) {
    Instability i{kind, particle, sim.steps(), sim.time(), value, limit, {}};
    i.message = "unstable at step " + std::to_string(sim.steps()) + " (t = " + fmt(sim.time()) +
                " s): " + what;
    throw InstabilityError(i);
}

// Index of the first particle with a non-finite entry in `c`, or n. A sum of
// x * 0 is 0 unless some x is infinite or NaN: one vectorisable pass.
std::size_t first_not_finite(const std::vector<double>& c) {
    double probe = 0.0;
    for (double v : c)
        probe += v * 0.0;
    if (probe == 0.0)
        return c.size();
    for (std::size_t i = 0; i < c.size(); ++i)
        if (!std::isfinite(c[i]))
            return i;
    return c.size();
}

void check_finite(const Simulation& sim) {
    const Particles& p = sim.particles();
    const struct {
        const Vec3Column* column;
        const char* name;
    } columns[] = {{&p.position, "position"},
                   {&p.velocity, "velocity"},
                   {&p.force, "force"},
                   {&p.spin, "spin"},
                   {&p.torque, "torque"}};
    for (const auto& [column, name] : columns)
        for (const std::vector<double>* c : {&column->x, &column->y, &column->z}) {
            const std::size_t i = first_not_finite(*c);
            if (i < c->size())
                fail(sim, InstabilityKind::not_finite, p.id[i], (*c)[i], 0.0,
                     "particle " + std::to_string(p.id[i]) + " has a non-finite " + name + " (" +
                         fmt((*c)[i]) + ")");
        }
}

void check_escape(const Simulation& sim, const DomainBox& box) {
    const Particles& p = sim.particles();
    const char axes[] = "xyz";
    for (std::size_t i = 0; i < p.size(); ++i) {
        const double x[3] = {p.position.x[i], p.position.y[i], p.position.z[i]};
        const double lo[3] = {box.lo.x, box.lo.y, box.lo.z};
        const double hi[3] = {box.hi.x, box.hi.y, box.hi.z};
        for (int a = 0; a < 3; ++a)
            if (!(x[a] >= lo[a] && x[a] <= hi[a]))
                fail(sim, InstabilityKind::left_domain, p.id[i], x[a], x[a] < lo[a] ? lo[a] : hi[a],
                     "particle " + std::to_string(p.id[i]) + " left the domain: " + axes[a] +
                         " = " + fmt(x[a]) + " m is outside [" + fmt(lo[a]) + ", " + fmt(hi[a]) +
                         "] m (stability.domain_min, domain_max)");
    }
    // A centre behind a plane, or outside a cylinder between its ends, has
    // passed through it: no contact force can bring it back.
    for (const WallDef& w : sim.walls()) {
        for (std::size_t i = 0; i < p.size(); ++i) {
            const Vec3 rel = p.position.get(i) - w.point;
            const double along = dot(rel, w.normal);
            double beyond = 0.0;
            if (w.kind == WallKind::plane)
                beyond = -along;
            else if (along >= 0.0 && along <= w.height)
                beyond = norm(rel - along * w.normal) - w.radius;
            if (beyond > 0.0)
                fail(sim, InstabilityKind::through_wall, p.id[i], beyond, 0.0,
                     "particle " + std::to_string(p.id[i]) + " passed through wall '" + w.name +
                         "': its centre is " + fmt(beyond) + " m beyond it");
        }
    }
    if (const Membrane* m = sim.membrane())
        if (const auto e = m->find_escape(p))
            fail(sim, InstabilityKind::out_of_membrane, p.id[e->particle], e->beyond, 0.0,
                 "particle " + std::to_string(p.id[e->particle]) +
                     " got out of the membrane: its centre is " + fmt(e->beyond) +
                     " m beyond the sheet and no contact holds it");
}

void check_overlap(const Simulation& sim, double limit) {
    const Particles& p = sim.particles();
    const PairList& pairs = sim.broad_phase().pairs();
    const PairContacts& pc = sim.pair_contacts();
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        const std::size_t i = pairs.first[k], j = pairs.partner[k];
        if (p.inv_mass[i] == 0.0 && p.inv_mass[j] == 0.0)
            continue; // two fixed particles (a rigid core) overlap by design
        const double ratio = pc.elastic_overlap(k) / std::min(p.radius[i], p.radius[j]);
        if (ratio > limit)
            fail(sim, InstabilityKind::overlap, p.id[i], ratio, limit,
                 "particles " + std::to_string(p.id[i]) + " and " + std::to_string(p.id[j]) +
                     " overlap by " + percent(ratio) +
                     " of the smaller radius (stability.max_overlap = " + percent(limit) + ")");
    }
    const WallPairList& wp = sim.broad_phase().wall_pairs();
    const ContactColumns& wc = sim.wall_contacts();
    for (std::size_t k = 0; k < wp.size(); ++k) {
        const std::size_t i = wp.particle[k];
        const double ratio = wc.overlap[k] / p.radius[i];
        if (ratio > limit)
            fail(sim, InstabilityKind::overlap, p.id[i], ratio, limit,
                 "particle " + std::to_string(p.id[i]) + " overlaps wall '" +
                     sim.walls()[wp.wall[k]].name + "' by " + percent(ratio) +
                     " of its radius (stability.max_overlap = " + percent(limit) + ")");
    }
}

struct Mechanical {
    double stored = 0.0;        // kinetic, rotational, elastic (normal and tangential springs)
    double gravitational = 0.0; // relative to the origin
    double total() const { return stored + gravitational; }
};

// The tangential springs store 1/2 k_t |s|^2 (F_t = -k_t s): up to a quarter
// of the normal energy at full mobilisation, which a release turns into
// motion, so the balance must count it.
double spring_energy(const Simulation& sim) {
    const Particles& p = sim.particles();
    const MaterialTable& m = sim.materials();
    return with_law(m.law(), [&]<class Law>() {
        const auto spring = [](const typename Law::Constants& c, double r_eff, double overlap,
                               Vec3 s) {
            return overlap > 0.0 ? 0.5 * Law::tangential_stiffness(c, r_eff, overlap) * dot(s, s)
                                 : 0.0;
        };
        double e = 0.0;
        const PairList& pairs = sim.broad_phase().pairs();
        const PairContacts& pc = sim.pair_contacts();
        for (std::size_t k = 0; k < pairs.size(); ++k) {
            const std::size_t i = pairs.first[k], j = pairs.partner[k];
            const double r_eff = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
            e += spring(m.pair<Law>(p.material[i], p.material[j]), r_eff, pc.elastic_overlap(k),
                        pc.shear.get(k));
        }
        const WallPairList& wp = sim.broad_phase().wall_pairs();
        const ContactColumns& wc = sim.wall_contacts();
        for (std::size_t k = 0; k < wp.size(); ++k) {
            const std::size_t i = wp.particle[k];
            e += spring(m.pair<Law>(p.material[i], sim.walls()[wp.wall[k]].material), p.radius[i],
                        wc.overlap[k], wc.shear.get(k));
        }
        return e;
    });
}

Mechanical mechanical_energy(const Simulation& sim) {
    const Energies e = sim.energies();
    return {e.translational + e.rotational + e.elastic + spring_energy(sim), e.gravitational};
}

// Power that fixed particles (moving at their prescribed velocity) put into
// the others: minus the contact force they receive, dotted with their velocity.
double fixed_particle_power(const Simulation& sim) {
    const Particles& p = sim.particles();
    double power = 0.0;
    if (p.flags.empty())
        return power;
    for (std::size_t i = 0; i < p.size(); ++i)
        if (p.flags[i] & flag_fixed)
            power -= dot(p.force.get(i) - p.mass[i] * sim.gravity(), p.velocity.get(i));
    return power;
}

} // namespace

const char* to_string(InstabilityKind kind) {
    switch (kind) {
    case InstabilityKind::not_finite:
        return "not_finite";
    case InstabilityKind::left_domain:
        return "left_domain";
    case InstabilityKind::through_wall:
        return "through_wall";
    case InstabilityKind::out_of_membrane:
        return "out_of_membrane";
    case InstabilityKind::overlap:
        return "overlap";
    case InstabilityKind::energy:
        return "energy";
    }
    return "unknown";
}

DomainBox default_domain(const Particles& p, const std::vector<WallDef>& walls) {
    DomainBox b{{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY}};
    const auto take = [&b](Vec3 c, double r) {
        b.lo = {std::min(b.lo.x, c.x - r), std::min(b.lo.y, c.y - r), std::min(b.lo.z, c.z - r)};
        b.hi = {std::max(b.hi.x, c.x + r), std::max(b.hi.y, c.y + r), std::max(b.hi.z, c.z + r)};
    };
    double r_max = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        take(p.position.get(i), p.radius[i]);
        r_max = std::max(r_max, p.radius[i]);
    }
    // A cylinder's ends, each within a sphere of its radius.
    for (const WallDef& w : walls)
        if (w.kind == WallKind::cylinder) {
            take(w.point, w.radius);
            take(w.point + w.height * w.normal, w.radius);
        }
    if (!(b.lo.x <= b.hi.x))
        return {{-INFINITY, -INFINITY, -INFINITY}, {INFINITY, INFINITY, INFINITY}};
    const double extent = std::max({b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z});
    const double margin = extent + 20.0 * r_max;
    b.lo -= Vec3{margin, margin, margin};
    b.hi += Vec3{margin, margin, margin};
    return b;
}

void StabilityMonitor::rebase(const Simulation& sim) {
    if (settings_.energy_tolerance <= 0.0)
        return;
    const Mechanical e = mechanical_energy(sim);
    budget_ = {e.total(), e.stored, e.gravitational, 0.0, 0.0};
}

double StabilityMonitor::boundary_power(const Simulation& sim,
                                        const std::vector<WallLoad>& loads) const {
    // Walls move at the velocity of this step; the particles receive minus
    // the force the wall does, and a cylinder's mantle moves out at dR/dt.
    double power = 0.0;
    for (std::size_t w = 0; w < loads.size(); ++w) {
        const WallDef& wall = sim.walls()[w];
        power -= dot(loads[w].force, wall.velocity);
        if (wall.kind == WallKind::cylinder)
            power -= loads[w].normal_load * wall.radial_velocity;
    }
    return power;
}

void StabilityMonitor::begin_step(const Simulation& sim) {
    if (settings_.energy_tolerance <= 0.0)
        return;
    loads_before_ = sim.wall_loads();
    fixed_power_before_ = fixed_particle_power(sim);
}

void StabilityMonitor::end_step(const Simulation& sim) {
    if (settings_.energy_tolerance <= 0.0)
        return;
    const double before = boundary_power(sim, loads_before_) + fixed_power_before_;
    const double after = boundary_power(sim, sim.wall_loads()) + fixed_particle_power(sim);
    const double w = 0.5 * sim.dt() * (before + after);
    budget_.work += w;
    budget_.work_magnitude += std::abs(w);
}

void StabilityMonitor::check_positions(const Simulation& sim) const {
    check_finite(sim);
    check_escape(sim, domain_);
}

void StabilityMonitor::check(const Simulation& sim, bool energy) const {
    check_positions(sim);
    if (settings_.max_overlap.value_or(0.0) > 0.0)
        check_overlap(sim, *settings_.max_overlap);
    if (!energy || settings_.energy_tolerance <= 0.0)
        return;
    // Energy may only grow by the work done on the particles. Numerical
    // error is measured against what the energy could be exchanged with:
    // the stored energy at the reference, the work that flowed either way,
    // and the gravitational energy released since.
    const Mechanical e = mechanical_energy(sim);
    const double excess = e.total() - (budget_.reference + budget_.work);
    const double scale = budget_.reference_stored + budget_.work_magnitude +
                         std::abs(e.gravitational - budget_.reference_gravitational);
    if (excess > settings_.energy_tolerance * scale) {
        const Particles& p = sim.particles();
        std::size_t fastest = 0;
        double v2 = -1.0;
        for (std::size_t i = 0; i < p.size(); ++i) {
            const Vec3 v = p.velocity.get(i);
            if (p.inv_mass[i] > 0.0 && dot(v, v) > v2)
                v2 = dot(v, v), fastest = i;
        }
        fail(sim, InstabilityKind::energy, p.size() ? p.id[fastest] : 0, excess,
             settings_.energy_tolerance * scale,
             "the energy grew without work input: " + fmt(e.total()) + " J against a budget of " +
                 fmt(budget_.reference + budget_.work) + " J (the reference state plus " +
                 fmt(budget_.work) + " J of boundary work), " + fmt(excess / scale * 100.0) +
                 " % of the energy scale " + fmt(scale) + " J (stability.energy_tolerance = " +
                 percent(settings_.energy_tolerance) + "); the fastest particle is " +
                 (p.size() ? std::to_string(p.id[fastest]) : std::string("none")) + " at " +
                 fmt(std::sqrt(std::max(v2, 0.0))) + " m/s");
    }
}

} // namespace crumble
