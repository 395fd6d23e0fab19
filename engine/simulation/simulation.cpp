#include "engine/simulation/simulation.hpp"

#include "engine/core/errors.hpp"
#include "engine/core/forces.hpp"
#include "engine/core/integrator.hpp"
#include "engine/core/morton.hpp"
#include "engine/core/stress.hpp"

#include <tbb/blocked_range.h>
#include <tbb/flow_graph.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <numbers>
#include <sstream>
#include <unordered_map>

namespace crumble {

namespace {

bool finite(Vec3 v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

std::string fmt(double v) {
    std::ostringstream s;
    s.precision(4);
    s << v;
    return s.str();
}

// The blocks' running maximum: `seen` becomes at least m.
void raise_to(std::atomic<double>& seen, double m) {
    double now = seen.load();
    while (m > now && !seen.compare_exchange_weak(now, m)) {
    }
}

} // namespace

using tbb::flow::continue_msg;
using Node = tbb::flow::continue_node<continue_msg>;

// The step graph. Nodes are created once; a step is one message through it.
struct Simulation::Graph {
    tbb::flow::graph graph;
    std::vector<std::unique_ptr<Node>> nodes;
    Node* entry = nullptr;

    template <class Body> Node* add(Body body) {
        nodes.push_back(std::make_unique<Node>(graph, [body](const continue_msg&) { body(); }));
        return nodes.back().get();
    }
};

Simulation::Simulation(WorldDef def)
    : materials_(def.materials, def.pairs), walls_(std::move(def.walls)), gravity_(def.gravity),
      broad_phase_(BroadPhaseSettings{}), dt_auto_(!def.dt), dt_fraction_(def.dt_fraction),
      needs_stress_(def.needs_stress || def.breakage.has_value()), force_kernel_(def.force_kernel),
      spatial_sort_(def.spatial_sort), breakage_(def.breakage), seed_(def.seed),
      next_id_(def.particles.size()) {
    const std::size_t n = def.particles.size();
    Particles& p = particles_;

    bool initial_spin = false;
    for (const ParticleDef& d : def.particles) {
        if (d.material >= materials_.size())
            throw InputError(d.origin + ": material index out of range");
        if (!(d.radius > 0.0) || !std::isfinite(d.radius))
            throw InputError(d.origin + ": radius must be a positive number, got " + fmt(d.radius));
        if (!finite(d.position) || !finite(d.velocity) || !finite(d.spin))
            throw InputError(d.origin + ": position, velocity and spin must be finite numbers");
        if (d.density < 0.0 || !std::isfinite(d.density))
            throw InputError(d.origin + ": density must be positive, got " + fmt(d.density));
        initial_spin |= d.spin.x != 0.0 || d.spin.y != 0.0 || d.spin.z != 0.0;
    }
    for (const WallDef& w : walls_) {
        if (w.material >= materials_.size())
            throw InputError("wall '" + w.name + "': material index out of range");
        if (std::abs(norm(w.normal) - 1.0) > 1e-12)
            throw InputError("wall '" + w.name + "': normal/axis must be a unit vector");
    }

    // Spin exists only where something can turn it or someone reads it.
    const bool spin = materials_.any_friction() || def.needs_spin || initial_spin;

    p.position.resize(n), p.velocity.resize(n), p.force.resize(n);
    p.radius.resize(n), p.inv_mass.resize(n), p.mass.resize(n);
    p.material.resize(n), p.id.resize(n);
    if (spin) {
        p.spin.resize(n), p.torque.resize(n), p.inv_inertia.resize(n);
    }
    bool any_fixed = false;
    for (const ParticleDef& d : def.particles)
        any_fixed |= d.fixed;
    if (any_fixed)
        p.flags.assign(n, 0);
    if (needs_stress_) {
        p.stress.resize(n);
        p.octahedral_shear.assign(n, 0.0);
    }
    if (breakable()) {
        p.parent.assign(n, no_parent);
        p.generation.assign(n, 0);
        p.strength.resize(n);
        pair_contacts_.tracks_birth_overlap = breakage_->sibling_contact != SiblingContact::full;
    }

    rayleigh_min_ = INFINITY;
    std::size_t smallest = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const ParticleDef& d = def.particles[i];
        const MaterialDef& m = materials_.material(d.material);
        const double density = d.density > 0.0 ? d.density : m.density;
        const double mass = density * 4.0 / 3.0 * std::numbers::pi * std::pow(d.radius, 3);
        p.position.set(i, d.position);
        p.velocity.set(i, d.velocity);
        p.radius[i] = d.radius;
        p.mass[i] = mass;
        p.inv_mass[i] = d.fixed ? 0.0 : 1.0 / mass;
        p.material[i] = d.material;
        p.id[i] = i;
        if (spin) {
            p.spin.set(i, d.spin);
            p.inv_inertia[i] = d.fixed ? 0.0 : 1.0 / (0.4 * mass * d.radius * d.radius);
        }
        if (d.fixed)
            p.flags[i] = flag_fixed;
        if (breakable()) {
            if (d.strength && !(*d.strength > 0.0))
                throw InputError(d.origin + ": strength must be positive, got " + fmt(*d.strength));
            p.strength[i] =
                d.strength ? *d.strength : weibull_strength(*breakage_, seed_, i, 2.0 * d.radius);
        }
        const double tr = materials_.critical_step(d.material, d.radius, density, mass);
        if (tr < rayleigh_min_) {
            rayleigh_min_ = tr;
            smallest = i;
        }
    }

    allow_dt_above_rayleigh_ = def.stability.allow_dt_above_rayleigh;
    const std::string critical = critical_step_name();
    if (def.dt) {
        if (!(*def.dt > 0.0))
            throw InputError("run.dt must be positive, got " + fmt(*def.dt));
        if (n > 0 && *def.dt > rayleigh_min_ && !allow_dt_above_rayleigh_)
            throw InputError("run.dt = " + fmt(*def.dt) + " s is unstable: it exceeds the " +
                             critical + " " + fmt(rayleigh_min_) + " s of the smallest particle (" +
                             def.particles[smallest].origin + ", radius " +
                             fmt(def.particles[smallest].radius) +
                             " m); use dt = \"auto\" or a step below the " + critical +
                             " "
                             "(or stability.allow_dt_above_rayleigh, for stability studies)");
        dt_ = *def.dt;
    } else {
        if (!(def.dt_fraction > 0.0 && (def.dt_fraction <= 1.0 || allow_dt_above_rayleigh_)))
            throw InputError("run.dt_fraction must be in (0, 1], got " + fmt(def.dt_fraction));
        if (n == 0)
            throw InputError("run.dt = \"auto\" needs at least one particle to take the " +
                             critical + " of");
        dt_ = def.dt_fraction * rayleigh_min_;
    }

    double r_min = INFINITY;
    for (double r : p.radius)
        r_min = std::min(r_min, r);
    const double skin = def.skin > 0.0 ? def.skin : (n > 0 ? 0.2 * r_min : 0.0);
    broad_phase_ = BroadPhase(BroadPhaseSettings{skin, def.rebuild_every, def.grid});
    rebuild_lists();

    // Refuse grossly overlapping starts: they would explode on the first step.
    const auto& pairs = broad_phase_.pairs();
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        const std::size_t i = pairs.first[k], j = pairs.partner[k];
        const double gap = norm(p.position.get(i) - p.position.get(j)) - p.radius[i] - p.radius[j];
        const double smaller = std::min(p.radius[i], p.radius[j]);
        if (-gap > def.max_initial_overlap * smaller)
            throw InputError(def.particles[i].origin + " and " + def.particles[j].origin +
                             " overlap by " + fmt(-gap) + " m, " + fmt(-gap / smaller * 100.0) +
                             " % of the smaller radius (run.max_initial_overlap = " +
                             fmt(def.max_initial_overlap * 100.0) + " %)");
    }
    const auto& wp = broad_phase_.wall_pairs();
    for (std::size_t k = 0; k < wp.size(); ++k) {
        const std::size_t i = wp.particle[k];
        WallTouch t;
        if (wall_touch(walls_[wp.wall[k]], p.position.get(i), p.radius[i], 0.0, t) &&
            -t.gap > def.max_initial_overlap * p.radius[i])
            throw InputError(def.particles[i].origin + " overlaps wall '" +
                             walls_[wp.wall[k]].name + "' by " + fmt(-t.gap) + " m, " +
                             fmt(-t.gap / p.radius[i] * 100.0) +
                             " % of its radius (run.max_initial_overlap = " +
                             fmt(def.max_initial_overlap * 100.0) + " %)");
    }

    // Files from other codes list their grains in any order; sort them once
    // now (after the checks above, which name particles by definition index).
    if (spatial_sort_)
        rebuild_neighbours();
    if (def.membrane) {
        const MembraneDef& m = *def.membrane;
        if (m.material >= materials_.size())
            throw InputError("membrane: material index out of range");
        for (const auto& w : {m.bottom_wall, m.top_wall})
            if (w && (*w >= walls_.size() || walls_[*w].kind != WallKind::plane))
                throw InputError("membrane: its end rings must follow plane walls");
        membrane_ = std::make_unique<Membrane>(m);
        move_membrane_ends();
    }

    wall_load_.assign(walls_.size(), WallLoad{});
    evaluate_forces(0.0);
    if (!def.stability.max_overlap)
        def.stability.max_overlap = breakable() ? 0.0 : 1.0;
    // The membrane's pressure work is not in the energy balance yet.
    if (membrane_)
        def.stability.energy_tolerance = 0.0;
    const DomainBox domain =
        def.stability.domain ? *def.stability.domain : default_domain(particles_, walls_);
    stability_ = StabilityMonitor(def.stability, domain);
    overlap_.valid = with_law(materials_.law(), []<class Law>() { return Law::valid_overlap; });
    stability_.rebase(*this);

    // The step graph, with only the nodes this scene needs (the stages'
    // reads and writes: simulation.hpp, "The step's stages").
    graph_ = std::make_unique<Graph>();
    Graph& g = *graph_;
    Node* drift = g.add([this] { stage_drift(); });
    // The stages run one after another, each a parallel loop over the
    // particle blocks. Two of them side by side would take a thread from
    // each other and hand blocks to the other core (see ParticleBlocks):
    // measured on bed-27000, the pair and wall stages side by side moved
    // one block in ten.
    Node* last = drift;
    const auto then = [&](Node* next) {
        tbb::flow::make_edge(*last, *next);
        last = next;
    };
    then(g.add([this] { stage_neighbours(); }));
    then(g.add([this] { stage_contacts(); }));
    if (membrane_)
        then(g.add([this] { update_membrane(dt_); }));
    then(g.add([this] { stage_finish(); }));
    // Splitting changes the storage every stage reads: it comes last.
    if (needs_stress_ && breakable())
        then(g.add([this] {
            if (automatic_breakage_ && steps_ % breakage_->check_every == 0)
                check_breakage();
        }));
    g.entry = drift;
}

// Stages that touch only a block's own particles run in that block's loop,
// so a step has three parallel loops (barriers), not seven: kick, drift and
// packing; the contact forces; sum and kick.
void Simulation::stage_drift() {
    std::atomic<double> moved2{0.0}; // the largest squared move since the lists' build
    blocks_.for_each(particles_.size(), [&](std::size_t first, std::size_t last) {
        kick_drift_and_pack(particles_, first, last, dt_, pair_packing_);
        const double m = broad_phase_.displacement2_since_build(particles_, first, last);
        raise_to(moved2, m);
    });
    max_displacement2_ = moved2.load();
    for (std::size_t k = 0; k < walls_.size(); ++k) {
        WallDef& w = walls_[k];
        if (w.servo) {
            // Positive speed moves towards the particles.
            double load = wall_load_[k].normal_load, stiffness = wall_load_[k].stiffness;
            if (w.servo->paired_with >= 0) {
                const WallLoad& partner =
                    wall_load_[static_cast<std::size_t>(w.servo->paired_with)];
                load = 0.5 * (load + partner.normal_load);
                stiffness = 0.5 * (stiffness + partner.stiffness);
            }
            const double v = servo_speed(*w.servo, load, stiffness, dt_);
            if (w.kind == WallKind::plane)
                w.velocity = v * w.normal;
            else
                w.radial_velocity = -v;
        }
        w.point += dt_ * w.velocity;
        w.radius += dt_ * w.radial_velocity;
    }
    if (membrane_) {
        membrane_->kick_and_drift(dt_);
        move_membrane_ends();
    }
}

void Simulation::stage_neighbours() {
    broad_phase_.count_step();
    if (broad_phase_.needs_rebuild(particles_, walls_, max_displacement2_)) {
        stability_.check_positions(*this);
        rebuild_neighbours();
    }
}

void Simulation::stage_contacts() {
    const bool walls = !walls_.empty();
    std::atomic<double> largest{0.0};
    blocks_.for_each(particles_.size(), [&](std::size_t first, std::size_t last) {
        double m = pair_forces(particles_, materials_, broad_phase_.pairs(), pair_contacts_,
                               pair_packing_, dt_, first, last, force_kernel_);
        if (walls)
            m = std::max(m, wall_forces(particles_, materials_, walls_, broad_phase_.wall_pairs(),
                                        wall_contacts_, pair_packing_, dt_, first, last,
                                        force_kernel_));
        raise_to(largest, m);
    });
    note_overlap(largest.load());
    if (walls)
        sum_wall_loads(particles_, materials_, walls_, broad_phase_.wall_pairs(), wall_contacts_,
                       wall_load_);
}

void Simulation::stage_finish() {
    const BoundaryContacts membrane = membrane_contacts();
    blocks_.for_each(particles_.size(), [&](std::size_t first, std::size_t last) {
        sum_particle_forces(particles_, materials_, broad_phase_.pairs(), pair_contacts_,
                            broad_phase_.wall_pairs(), wall_contacts_, gravity_, membrane, first,
                            last, force_kernel_);
        kick(particles_, first, last, dt_);
    });
    if (membrane_)
        membrane_->kick(dt_);
    time_ += dt_;
    ++steps_;
    stress_current_ = false;
    blocks_.end_step();
}

Simulation::~Simulation() = default;

std::size_t Simulation::wall_index(const std::string& name) const {
    for (std::size_t w = 0; w < walls_.size(); ++w)
        if (walls_[w].name == name)
            return w;
    throw InputError("no wall is named '" + name + "'");
}

void Simulation::rebuild_neighbours() {
    if (spatial_sort_) {
        const std::vector<std::uint64_t> ids_before = particles_.id;
        particles_.permute(morton_order(particles_));
        rebuild_lists(&ids_before);
        // The partner records follow the storage order: a step's rebuild
        // comes between the drift that packed them and the pair stage.
        blocks_.for_each(particles_.size(), [&](std::size_t first, std::size_t last) {
            pack_partners(particles_, first, last, dt_, pair_packing_);
        });
        ++spatial_sorts_;
    } else {
        rebuild_lists();
    }
}

void Simulation::rebuild_lists(const std::vector<std::uint64_t>* ids_of_old_lists) {
    broad_phase_.rebuild(particles_, walls_, pair_contacts_, wall_contacts_, ids_of_old_lists);
    fit_to_lists();
}

void Simulation::fit_to_lists() {
    blocks_.split(particles_.size(), broad_phase_.pairs().offset.data());
    size_pair_packing(pair_packing_, particles_.size());
}

void Simulation::evaluate_forces(double spring_dt) {
    compute_pair_forces(blocks_, particles_, materials_, broad_phase_.pairs(), pair_contacts_,
                        pair_packing_, spring_dt, force_kernel_);
    compute_wall_forces(blocks_, particles_, materials_, walls_, broad_phase_.wall_pairs(),
                        wall_contacts_, pair_packing_, spring_dt, wall_load_, force_kernel_);
    if (membrane_)
        update_membrane(spring_dt);
    sum_particle_forces(blocks_, particles_, materials_, broad_phase_.pairs(), pair_contacts_,
                        broad_phase_.wall_pairs(), wall_contacts_, gravity_, membrane_contacts(),
                        force_kernel_);
    stress_current_ = false;
}

void Simulation::update_stress() {
    if (!needs_stress_ || stress_current_)
        return;
    sum_particle_stress(blocks_, particles_, broad_phase_.pairs(), pair_contacts_,
                        broad_phase_.wall_pairs(), wall_contacts_, membrane_contacts(),
                        force_kernel_);
    stress_current_ = true;
}

const Particles& Simulation::particles_with_stress() const {
    // A Simulation is never const itself; only its readers' view of it is.
    const_cast<Simulation*>(this)->update_stress();
    return particles_;
}

void Simulation::update_membrane(double spring_dt) {
    Membrane& m = *membrane_;
    if (m.built_with() != broad_phase_.rebuilds() || m.needs_rebuild(broad_phase_.skin())) {
        m.rebuild(particles_, broad_phase_.skin());
        m.set_built_with(broad_phase_.rebuilds());
    }
    m.compute_forces(blocks_, particles_, materials_, spring_dt);
    const ContactColumns& mc = m.contacts();
    double largest = 0.0;
    for (std::size_t k = 0; k < m.candidates().size(); ++k)
        largest = std::max(largest, mc.overlap[k] / particles_.radius[m.candidates().particle[k]]);
    note_overlap(largest);
}

void Simulation::note_overlap(double ratio) {
    if (!(ratio > overlap_.largest))
        return;
    overlap_.largest = ratio;
    if (!overlap_.first_invalid && ratio > overlap_.valid)
        overlap_.first_invalid = OverlapExcess{steps_, time_, ratio};
}

void Simulation::move_membrane_ends() {
    Membrane& m = *membrane_;
    const auto& d = m.def();
    const auto z = [&](std::optional<std::size_t> w, double fixed) {
        return w ? walls_[*w].point.z : fixed;
    };
    const auto vz = [&](std::optional<std::size_t> w) { return w ? walls_[*w].velocity.z : 0.0; };
    m.follow_platens(z(d.bottom_wall, d.bottom), z(d.top_wall, d.top), vz(d.bottom_wall),
                     vz(d.top_wall));
}

BoundaryContacts Simulation::membrane_contacts() const {
    if (!membrane_)
        return {};
    return {&membrane_->candidates(), &membrane_->contacts()};
}

void Simulation::step() {
    stability_.begin_step(*this);
    graph_->entry->try_put(continue_msg{});
    graph_->graph.wait_for_all();
    stability_.end_step(*this);
    if (stability_.check_due(steps_))
        stability_.check(*this);
}

SimulationState Simulation::state() const {
    return {particles_with_stress(),
            walls_,
            wall_load_,
            broad_phase_.state(),
            pair_contacts_,
            wall_contacts_,
            dt_,
            rayleigh_min_,
            time_,
            steps_,
            next_id_,
            breakages_,
            originals_broken_,
            automatic_breakage_,
            stability_.budget(),
            overlap_,
            membrane_ ? std::optional(membrane_->state()) : std::nullopt};
}

void Simulation::restore(SimulationState s) {
    const Particles& p = s.particles;
    const bool same_columns =
        p.has_spin() == particles_.has_spin() && p.has_stress() == particles_.has_stress() &&
        p.has_lineage() == particles_.has_lineage() && p.flags.empty() == particles_.flags.empty();
    if (!same_columns || s.walls.size() != walls_.size() || s.wall_loads.size() != walls_.size() ||
        s.pair_contacts.tracks_birth_overlap != pair_contacts_.tracks_birth_overlap ||
        s.membrane.has_value() != (membrane_ != nullptr))
        throw InputError(
            "checkpoint: its state does not fit the scene (columns, walls or membrane differ)");
    for (std::uint32_t m : p.material)
        if (m >= materials_.size())
            throw InputError("checkpoint: a particle's material is not in the scene");
    if (membrane_)
        membrane_->restore(std::move(*s.membrane));
    for (std::size_t w = 0; w < walls_.size(); ++w) {
        if (s.walls[w].name != walls_[w].name)
            throw InputError("checkpoint: wall " + std::to_string(w) + " is '" + s.walls[w].name +
                             "', the scene's is '" + walls_[w].name + "'");
        // What moves: the rest (kind, material) is the scene's.
        WallDef& to = walls_[w];
        const WallDef& from = s.walls[w];
        to.point = from.point, to.normal = from.normal, to.radius = from.radius;
        to.height = from.height, to.velocity = from.velocity;
        to.radial_velocity = from.radial_velocity, to.servo = from.servo;
    }
    particles_ = std::move(s.particles);
    wall_load_ = std::move(s.wall_loads);
    broad_phase_.restore(std::move(s.broad_phase));
    fit_to_lists();
    pair_contacts_ = std::move(s.pair_contacts);
    wall_contacts_ = std::move(s.wall_contacts);
    dt_ = s.dt, rayleigh_min_ = s.rayleigh_min, time_ = s.time, steps_ = s.steps;
    next_id_ = s.next_id, breakages_ = s.breakages, originals_broken_ = s.originals_broken;
    automatic_breakage_ = s.automatic_breakage;
    stability_.set_budget(s.energy_budget);
    overlap_.largest = s.overlap.largest, overlap_.first_invalid = s.overlap.first_invalid;
    breakage_events_.clear();
    stress_current_ = true; // saved by state(), which brings it up to date
}

std::size_t Simulation::check_breakage() {
    update_stress();
    Particles& p = particles_;
    const BreakageSettings& b = *breakage_;
    // Candidates in id order, so that new ids (and the strengths keyed by
    // them) do not depend on storage order.
    std::vector<std::pair<std::uint64_t, std::size_t>> breaking;
    std::vector<Vec3> direction;
    std::vector<double> measures;
    with_criterion(b.criterion, [&]<class Criterion>() {
        const LargestContacts largest =
            Criterion::needs_largest_contacts ? largest_contacts() : LargestContacts{};
        const CriterionLoads loads{p, largest};
        for (std::size_t i = 0; i < p.size(); ++i) {
            if (Criterion::measure(loads, i) < p.strength[i] || p.inv_mass[i] == 0.0)
                continue;
            if (b.min_diameter > 0.0 && 2.0 * p.radius[i] < b.min_diameter)
                continue;
            breaking.push_back({p.id[i], i});
        }
        std::sort(breaking.begin(), breaking.end());
        // All directions first: each split reads the stress of the state checked.
        for (const auto& [id, i] : breaking) {
            direction.push_back(Criterion::split_direction(loads, i));
            measures.push_back(Criterion::measure(loads, i));
        }
    });
    if (breaking.empty())
        return 0;
    std::vector<double> held; // by each breaking grain's contacts, for sibling_contact = "energy"
    if (b.sibling_contact == SiblingContact::energy)
        held = contact_energy(breaking);
    const std::size_t events_before = breakage_events_.size();
    for (std::size_t k = 0; k < breaking.size(); ++k)
        split(breaking[k].second, direction[k], measures[k]);

    rebuild_lists();
    if (pair_contacts_.tracks_birth_overlap) {
        // The halves of each split start with their birth overlap inert, or
        // with the part of it that stores their parent's contact energy.
        const auto& pairs = broad_phase_.pairs();
        std::unordered_map<std::uint64_t, std::size_t> where;
        for (std::size_t e = events_before; e < breakage_events_.size(); ++e)
            for (std::uint64_t child : breakage_events_[e].children)
                where[child] = 0;
        for (std::size_t i = 0; i < p.size(); ++i)
            if (auto it = where.find(p.id[i]); it != where.end())
                it->second = i;
        for (std::size_t e = events_before; e < breakage_events_.size(); ++e) {
            std::size_t a = where[breakage_events_[e].children[0]];
            std::size_t c = where[breakage_events_[e].children[1]];
            if (a > c)
                std::swap(a, c);
            const double overlap =
                p.radius[a] + p.radius[c] - norm(p.position.get(a) - p.position.get(c));
            double inert = overlap;
            if (!held.empty()) {
                // The overlap whose law's energy is what the parent held.
                const double r_eff = p.radius[a] * p.radius[c] / (p.radius[a] + p.radius[c]);
                const double elastic = with_law(materials_.law(), [&]<class Law>() {
                    return Law::overlap_storing(materials_.pair<Law>(p.material[a], p.material[c]),
                                                r_eff, held[e - events_before]);
                });
                inert = overlap - std::min(elastic, overlap);
            }
            for (std::uint32_t k = pairs.offset[a]; k < pairs.offset[a + 1]; ++k)
                if (pairs.partner[k] == c)
                    pair_contacts_.birth_overlap[k] = inert;
        }
    }

    refresh();
    return breaking.size();
}

void Simulation::refresh() {
    rayleigh_min_ = current_smallest_rayleigh_time();
    if (dt_auto_) {
        dt_ = dt_fraction_ * rayleigh_min_;
    } else if (dt_ > rayleigh_min_ && !allow_dt_above_rayleigh_) {
        throw std::runtime_error(
            "run.dt = " + fmt(dt_) + " s is now unstable: the smallest " + critical_step_name() +
            " is down to " + fmt(rayleigh_min_) +
            " s; use dt = \"auto\" or a comminution limit (breakage.min_diameter)");
    }
    evaluate_forces(0.0);
    stability_.rebase(*this); // the sizes changed: a new energy reference
}

void Simulation::stop() {
    Particles& p = particles_;
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (p.inv_mass[i] == 0.0)
            continue; // fixed particles keep their prescribed motion
        p.velocity.set(i, {});
        if (p.has_spin())
            p.spin.set(i, {});
    }
    stability_.rebase(*this);
}

void Simulation::reassign_material(std::uint32_t from, std::uint32_t to) {
    const MaterialDef& a = materials_.material(from);
    const MaterialDef& b = materials_.material(to);
    if (a.law != b.law || a.shear_modulus != b.shear_modulus || a.poisson != b.poisson ||
        a.normal_stiffness != b.normal_stiffness ||
        a.tangential_stiffness != b.tangential_stiffness || a.density != b.density)
        throw InputError("reassign_material: " + a.name + " and " + b.name +
                         " differ in elastic constants or density");
    for (std::uint32_t& m : particles_.material)
        if (m == from)
            m = to;
}

void Simulation::scale_radii(double factor) {
    Particles& p = particles_;
    const double mass_factor = factor * factor * factor;
    for (std::size_t i = 0; i < p.size(); ++i) {
        p.radius[i] *= factor;
        p.mass[i] *= mass_factor;
        p.inv_mass[i] /= mass_factor;
        if (p.has_spin())
            p.inv_inertia[i] /= mass_factor * factor * factor;
    }
    rebuild_lists();
    refresh();
}

template <class Visit> void Simulation::visit_stored_energy(bool membrane, Visit visit) const {
    const Particles& p = particles_;
    with_law(materials_.law(), [&]<class Law>() {
        const auto& pairs = broad_phase_.pairs();
        for (std::size_t k = 0; k < pairs.size(); ++k) {
            const double overlap = pair_contacts_.elastic_overlap(k);
            if (overlap <= 0.0)
                continue;
            const std::size_t i = pairs.first[k], j = pairs.partner[k];
            const double r_eff = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
            visit(i, j,
                  Law::stored_energy(materials_.pair<Law>(p.material[i], p.material[j]), r_eff,
                                     overlap));
        }
        const auto& wp = broad_phase_.wall_pairs();
        for (std::size_t k = 0; k < wp.size(); ++k) {
            if (wall_contacts_.overlap[k] <= 0.0)
                continue;
            const std::size_t i = wp.particle[k];
            visit(
                i, std::nullopt,
                Law::stored_energy(materials_.pair<Law>(p.material[i], walls_[wp.wall[k]].material),
                                   p.radius[i], wall_contacts_.overlap[k]));
        }
        if (membrane && membrane_) {
            const auto& mp = membrane_->candidates();
            const ContactColumns& mc = membrane_->contacts();
            const std::uint32_t rubber = membrane_->def().material;
            for (std::size_t k = 0; k < mp.size(); ++k) {
                const std::size_t i = mp.particle[k];
                if (mc.overlap[k] > 0.0)
                    visit(i, std::nullopt,
                          Law::stored_energy(materials_.pair<Law>(p.material[i], rubber),
                                             p.radius[i], mc.overlap[k]));
            }
        }
    });
}

std::vector<double>
Simulation::contact_energy(const std::vector<std::pair<std::uint64_t, std::size_t>>& grains) const {
    const Particles& p = particles_;
    std::vector<std::size_t> slot(p.size(), grains.size());
    for (std::size_t k = 0; k < grains.size(); ++k)
        slot[grains[k].second] = k;
    std::vector<double> held(grains.size(), 0.0);
    const auto add = [&](std::size_t g, double u) {
        if (slot[g] < grains.size())
            held[slot[g]] += u;
    };
    visit_stored_energy(true, [&](std::size_t i, std::optional<std::size_t> j, double u) {
        add(i, u);
        if (j)
            add(*j, u);
    });
    return held;
}

LargestContacts Simulation::largest_contacts() const {
    const Particles& p = particles_;
    LargestContacts out{std::vector<double>(p.size(), 0.0), std::vector<Vec3>(p.size())};
    // A contact's normal force is its force along its normal (both on the
    // first particle, the normal pointing to it): positive in compression.
    const auto offer = [&](std::size_t i, double fn, Vec3 n) {
        if (fn > out.force[i])
            out.force[i] = fn, out.normal[i] = n;
    };
    const auto& pairs = broad_phase_.pairs();
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        if (pair_contacts_.overlap(k) <= 0.0)
            continue;
        const Vec3 n = pair_contacts_.normal(k);
        const double fn = dot(pair_contacts_.force(k), n);
        offer(pairs.first[k], fn, n);
        offer(pairs.partner[k], fn, n);
    }
    const auto& wp = broad_phase_.wall_pairs();
    for (std::size_t k = 0; k < wp.size(); ++k)
        if (wall_contacts_.overlap[k] > 0.0)
            offer(wp.particle[k], dot(wall_contacts_.force.get(k), wall_contacts_.normal.get(k)),
                  wall_contacts_.normal.get(k));
    if (membrane_) {
        const auto& mp = membrane_->candidates();
        const ContactColumns& mc = membrane_->contacts();
        for (std::size_t k = 0; k < mp.size(); ++k)
            if (mc.overlap[k] > 0.0)
                offer(mp.particle[k], dot(mc.force.get(k), mc.normal.get(k)), mc.normal.get(k));
    }
    return out;
}

void Simulation::split(std::size_t i, Vec3 direction, double measure) {
    Particles& p = particles_;
    const BreakageSettings& b = *breakage_;
    const Split s = split_along(p.radius[i], direction);
    const std::size_t j = p.size();
    p.push_copy(i);

    BreakageEvent e;
    e.time = time_;
    e.parent = p.id[i];
    e.criterion = b.criterion;
    e.measure = measure;
    e.strength = p.strength[i];
    e.position = p.position.get(i);
    e.generation = p.generation[i] + 1;
    e.children[0] = next_id_++;
    e.children[1] = next_id_++;
    if (p.generation[i] == 0)
        ++originals_broken_;

    // Halves of the parent's mass (density scaling: heavier by 2^(2/3), which
    // keeps r sqrt(rho), and so the Rayleigh time, of the parent). Below
    // density_scaling_below, the density that gives a sphere of that
    // diameter's Rayleigh time.
    double mass = 0.5 * p.mass[i] * (b.density_scaling ? std::cbrt(4.0) : 1.0);
    if (b.density_scaling_below > 0.0 && 2.0 * s.radius < b.density_scaling_below) {
        const double grain_density = materials_.material(p.material[i]).density;
        const double ratio = b.density_scaling_below / (2.0 * s.radius);
        mass = std::max(mass, grain_density * sphere_volume(s.radius) * ratio * ratio);
    }
    const Vec3 centre = p.position.get(i), v = p.velocity.get(i);
    const Vec3 w = p.has_spin() ? p.spin.get(i) : Vec3{};
    const std::size_t halves[2] = {i, j};
    for (int h = 0; h < 2; ++h) {
        const std::size_t k = halves[h];
        const Vec3 offset = h == 0 ? s.offset : -s.offset;
        p.position.set(k, centre + offset);
        p.velocity.set(k, v + cross(w, offset)); // the parent's rigid velocity field
        p.force.set(k, {});
        p.radius[k] = s.radius;
        p.mass[k] = mass;
        p.inv_mass[k] = 1.0 / mass;
        if (p.has_spin()) {
            p.inv_inertia[k] = 1.0 / (0.4 * mass * s.radius * s.radius);
            p.torque.set(k, {});
        }
        p.id[k] = e.children[h];
        p.parent[k] = e.parent;
        p.generation[k] = e.generation;
        p.strength[k] = weibull_strength(b, seed_, p.id[k], 2.0 * s.radius);
    }
    breakage_events_.push_back(e);
    ++breakages_;
}

std::size_t Simulation::break_and_relax(const std::function<void()>& relax) {
    const bool automatic = automatic_breakage_;
    automatic_breakage_ = false;
    std::size_t total = 0;
    while (const std::size_t n = check_breakage()) {
        total += n;
        relax();
    }
    automatic_breakage_ = automatic;
    return total;
}

std::size_t Simulation::break_and_relax(std::uint64_t relax_steps) {
    return break_and_relax([&] {
        for (std::uint64_t s = 0; s < relax_steps; ++s)
            step();
    });
}

std::string Simulation::critical_step_name() const {
    return with_law(materials_.law(),
                    []<class Law>() { return std::string(Law::critical_step_name); });
}

double Simulation::current_smallest_rayleigh_time() const {
    const Particles& p = particles_;
    double t = INFINITY;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const double r = p.radius[i];
        const double density = p.mass[i] / (4.0 / 3.0 * std::numbers::pi * r * r * r);
        t = std::min(t, materials_.critical_step(p.material[i], r, density, p.mass[i]));
    }
    return t;
}

double Simulation::broken_mass_fraction() const {
    const Particles& p = particles_;
    if (!p.has_lineage())
        return 0.0;
    double broken = 0.0, total = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        total += p.mass[i];
        if (p.generation[i] > 0)
            broken += p.mass[i];
    }
    return total > 0.0 ? broken / total : 0.0;
}

std::vector<std::size_t> Simulation::particles_by_generation() const {
    std::vector<std::size_t> count;
    for (std::uint32_t g : particles_.generation) {
        if (g >= count.size())
            count.resize(g + 1, 0);
        ++count[g];
    }
    return count;
}

std::size_t Simulation::touching_contacts() const {
    std::size_t count = 0;
    for (std::size_t k = 0; k < pair_contacts_.size(); ++k)
        count += pair_contacts_.overlap(k) > 0.0;
    for (double d : wall_contacts_.overlap)
        count += d > 0.0;
    if (membrane_)
        for (double d : membrane_->contacts().overlap)
            count += d > 0.0;
    return count;
}

double Simulation::max_overlap_ratio() const {
    const Particles& p = particles_;
    const auto& pairs = broad_phase_.pairs();
    double worst = 0.0;
    for (std::size_t k = 0; k < pairs.size(); ++k)
        worst = std::max(worst, pair_contacts_.elastic_overlap(k) /
                                    std::min(p.radius[pairs.first[k]], p.radius[pairs.partner[k]]));
    const auto& wp = broad_phase_.wall_pairs();
    for (std::size_t k = 0; k < wp.size(); ++k)
        worst = std::max(worst, wall_contacts_.overlap[k] / p.radius[wp.particle[k]]);
    if (membrane_) {
        const auto& mp = membrane_->candidates();
        for (std::size_t k = 0; k < mp.size(); ++k)
            worst = std::max(worst, membrane_->contacts().overlap[k] / p.radius[mp.particle[k]]);
    }
    return worst;
}

Energies Simulation::energies() const {
    const Particles& p = particles_;
    Energies e;
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (p.inv_mass[i] == 0.0)
            continue; // fixed particles are boundaries, not part of the system
        const Vec3 v = p.velocity.get(i);
        e.translational += 0.5 * p.mass[i] * dot(v, v);
        if (p.has_spin()) {
            const Vec3 w = p.spin.get(i);
            e.rotational += 0.5 / p.inv_inertia[i] * dot(w, w);
        }
        e.gravitational -= p.mass[i] * dot(gravity_, p.position.get(i));
    }
    visit_stored_energy(false,
                        [&](std::size_t, std::optional<std::size_t>, double u) { e.elastic += u; });
    return e;
}

} // namespace crumble
