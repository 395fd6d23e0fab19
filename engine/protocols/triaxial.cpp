#include "engine/protocols/triaxial.hpp"

#include "engine/core/errors.hpp"
#include "engine/protocols/packing.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace crumble {

namespace {

constexpr double pi = std::numbers::pi;

std::string fmt(double v, int precision = 4) {
    std::ostringstream s;
    s.precision(precision);
    s << v;
    return s.str();
}

double solid_volume(const Particles& p) {
    double v = 0.0;
    for (double r : p.radius)
        v += 4.0 / 3.0 * pi * r * r * r;
    return v;
}

// The walls of the cell: bottom and top platens, the lateral boundary.
enum CellWall : std::size_t { bottom = 0, top = 1, side = 2 };

std::vector<WallDef> cell_walls(const TriaxialDef& def, std::uint32_t platen_material) {
    WallDef b;
    b.name = "bottom";
    b.material = platen_material;
    b.normal = {0, 0, 1};
    WallDef t = b;
    t.name = "top";
    t.point = {0, 0, def.height};
    t.normal = {0, 0, -1};
    WallDef s;
    s.name = "cell";
    s.kind = WallKind::cylinder;
    s.material = platen_material;
    s.point = {0, 0, -0.5 * def.height};
    s.normal = {0, 0, 1};
    s.radius = 0.5 * def.diameter;
    s.height = 2.0 * def.height; // reaches past both platens whatever they do
    return {b, t, s};
}

double final_grain_radius(const TriaxialDef& def) {
    const double cell_volume = pi * 0.25 * def.diameter * def.diameter * def.height;
    return std::cbrt(3.0 * cell_volume /
                     ((1.0 + def.void_ratio) * 4.0 * pi * static_cast<double>(def.grains)));
}

} // namespace

void check_triaxial(const WorldDef& world, const TriaxialDef& def) {
    if (!world.particles.empty() || !world.walls.empty())
        throw InputError(
            "triaxial: the protocol makes the specimen and its cell; the scene must have "
            "no [[particle]], [[particles_file]], generators or [[wall]]");
    const double grain_radius = final_grain_radius(def);
    if (std::abs(2.0 * grain_radius - def.grain_diameter) > 0.01 * def.grain_diameter)
        throw InputError("triaxial: " + std::to_string(def.grains) + " grains at void ratio " +
                         fmt(def.void_ratio) + " in " + fmt(def.height) + " x " +
                         fmt(def.diameter) + " m have a diameter of " + fmt(2.0 * grain_radius) +
                         " m, not grain_diameter = " + fmt(def.grain_diameter) +
                         " m; change one of them");
}

namespace {

// Table 1: the platens and the cell are frictionless. The grains' material,
// without friction, for them (and for the grains while they expand).
MaterialDef frictionless(const MaterialDef& grains) {
    MaterialDef smooth = grains;
    smooth.name += " (frictionless)";
    smooth.friction = 0.0;
    return smooth;
}

// 1. A random packing at a fraction of the final size in the rigid cell,
// then radius expansion, frictionless.
TriaxialSpecimen expand_specimen(const WorldDef& world, const TriaxialDef& def,
                                 const TriaxialCallbacks& cb) {
    const double radius = 0.5 * def.diameter;
    const double grain_radius = final_grain_radius(def);
    WorldDef prep = world;
    prep.breakage.reset();
    prep.materials.push_back(frictionless(world.materials.at(def.material)));
    const auto smooth_index = static_cast<std::uint32_t>(prep.materials.size() - 1);
    prep.materials[def.material].friction = 0.0;
    prep.walls = cell_walls(def, smooth_index);

    RandomPackingDef pack;
    pack.name = "triaxial specimen";
    pack.material = def.material;
    pack.count = def.grains;
    pack.radius_min = pack.radius_max = def.expansion_start * grain_radius;
    pack.region = RegionKind::cylinder;
    pack.cylinder_radius = radius;
    pack.cylinder_height = def.height;
    prep.particles = random_packing(pack, {}, world.seed, 0);
    Simulation expand(prep);
    const int stages = 50;
    const double factor = std::pow(1.0 / def.expansion_start, 1.0 / stages);
    for (int k = 0; k < stages; ++k) {
        expand.scale_radii(factor);
        for (std::uint64_t s = 0; s < def.expansion_steps / stages; ++s) {
            expand.step();
            cb.on_step(expand);
        }
    }
    // Let the last growth's overlaps push the grains apart (to 0.1 % of a
    // radius), then stop them: frictionless and below jamming they would
    // rattle rather than settle, and the isotropic compression packs them.
    for (std::uint64_t s = 0; s < def.expansion_steps && expand.max_overlap_ratio() > 1e-3; ++s) {
        expand.step();
        cb.on_step(expand);
    }
    expand.stop();
    const Particles& p = expand.particles();
    const double cell_volume = pi * radius * radius * def.height;
    cb.on_stage("sample", "radius expansion of " + std::to_string(def.grains) +
                              " grains to d = " + fmt(2.0 * p.radius[0]) + " m: void ratio " +
                              fmt(cell_volume / solid_volume(p) - 1.0) + " (target " +
                              fmt(def.void_ratio) + "), largest overlap " +
                              fmt(expand.max_overlap_ratio() * 100.0, 3) + " % of the radius, " +
                              std::to_string(expand.steps()) + " steps");
    return {p.position, p.radius, p.material, expand.max_overlap_ratio()};
}

// 2. The test's world: frictional, breakable, the specimen in the rigid cell
// or in the membrane that replaces it.
// The grains' material during isotropic compression: a copy of theirs with
// `compression_friction`, appended to the test's materials, when the scene has one.
std::optional<std::uint32_t> compression_material(const WorldDef& world, const TriaxialDef& def) {
    if (!def.compression_friction)
        return std::nullopt;
    const std::size_t membrane = def.boundary == TriaxialBoundary::membrane ? 1 : 0;
    return static_cast<std::uint32_t>(world.materials.size() + 1 + membrane);
}

WorldDef test_world(const WorldDef& world, const TriaxialDef& def, const TriaxialSpecimen& sp) {
    const double radius = 0.5 * def.diameter;
    const double grain_radius = final_grain_radius(def);
    WorldDef test = world;
    const MaterialDef smooth = frictionless(world.materials.at(def.material));
    test.materials.push_back(smooth);
    const auto smooth_index = static_cast<std::uint32_t>(test.materials.size() - 1);
    test.walls = cell_walls(def, smooth_index);
    if (def.boundary == TriaxialBoundary::membrane) {
        // The membrane's contacts are set by a modulus and Poisson's ratio.
        if (smooth.law != law_index<HertzMindlin>())
            throw InputError("triaxial: the membrane's contacts are Hertz (membrane_shear_modulus, "
                             "membrane_poisson); its grains' material '" +
                             world.materials.at(def.material).name +
                             "' must take law = \"hertz\" (or boundary = \"cylinder\")");
        test.walls.pop_back();
        MaterialDef rubber = smooth;
        rubber.name = "membrane";
        rubber.shear_modulus = def.membrane_shear_modulus;
        rubber.poisson = def.membrane_poisson;
        rubber.density = 1000.0;
        test.materials.push_back(rubber);
        MembraneDef m;
        m.radius = radius;
        m.bottom = 0.0;
        m.top = def.height;
        m.nodes_around =
            def.membrane_nodes_around > 0
                ? def.membrane_nodes_around
                : std::max(12,
                           static_cast<int>(std::lround(pi * def.diameter / def.grain_diameter)));
        m.pressure = def.confining_pressure;
        m.tension_stiffness = def.membrane_tension_stiffness;
        const double grain_mass = world.materials.at(def.material).density * 4.0 / 3.0 * pi *
                                  grain_radius * grain_radius * grain_radius;
        m.node_mass = def.membrane_node_mass > 0.0 ? def.membrane_node_mass : 0.1 * grain_mass;
        m.damping = def.membrane_damping;
        m.material = static_cast<std::uint32_t>(test.materials.size() - 1);
        m.bottom_wall = bottom;
        m.top_wall = top;
        test.membrane = m;
    }
    const std::optional<std::uint32_t> compressing = compression_material(world, def);
    if (compressing) {
        MaterialDef loose = world.materials.at(def.material);
        loose.name += " (isotropic compression)";
        loose.friction = *def.compression_friction;
        test.materials.push_back(loose);
        if (test.materials.size() != *compressing + 1)
            throw std::logic_error("triaxial: compression material index");
    }
    for (std::size_t i = 0; i < sp.radius.size(); ++i) {
        ParticleDef d;
        d.material = compressing && sp.material[i] == def.material ? *compressing : sp.material[i];
        d.radius = sp.radius[i];
        d.position = sp.position.get(i);
        d.origin = "specimen grain " + std::to_string(i);
        test.particles.push_back(d);
    }
    test.max_initial_overlap = std::max(world.max_initial_overlap, 2.0 * sp.max_overlap_ratio);
    return test;
}

} // namespace

void run_triaxial(const WorldDef& world, const TriaxialDef& def, const TriaxialCallbacks& cb,
                  std::optional<TriaxialResume> resume) {
    check_triaxial(world, def);
    const bool resumed = resume.has_value();
    TriaxialProgress progress;
    if (resumed)
        progress = std::move(resume->progress);
    else
        progress.specimen = expand_specimen(world, def, cb);
    Simulation sim(test_world(world, def, progress.specimen));
    if (sim.breakable())
        sim.set_automatic_breakage(false);

    const bool membrane = def.boundary == TriaxialBoundary::membrane;
    const double s3 = def.confining_pressure;
    const auto height = [&] { return sim.walls()[top].point.z - sim.walls()[bottom].point.z; };
    const auto cell_radius = [&] { return sim.walls()[side].radius; };
    const auto load = [&](std::size_t w) { return sim.wall_loads()[w].normal_load; };
    // The specimen's volume: from the membrane's closed surface, or the cell's cylinder.
    const auto volume = [&] {
        return membrane ? sim.membrane()->volume() : pi * cell_radius() * cell_radius() * height();
    };
    // What the lateral boundary transmits to the grains.
    const auto radial_stress = [&] {
        return membrane ? sim.membrane()->transmitted_pressure()
                        : load(side) / (2.0 * pi * cell_radius() * height());
    };
    WallServo servo;
    servo.gain = def.servo_gain;
    servo.max_speed = def.servo_max_speed;
    if (!membrane)
        sim.set_servo(side, servo);
    servo.paired_with = top;
    sim.set_servo(bottom, servo);
    servo.paired_with = bottom;
    sim.set_servo(top, servo);
    // The lateral target follows the cell's current area; the platens' the
    // current cross-section.
    const auto update_targets = [&](bool platens) {
        if (!membrane)
            sim.set_servo_target(side, s3 * 2.0 * pi * cell_radius() * height());
        if (platens) {
            const double area = volume() / height();
            sim.set_servo_target(bottom, s3 * area);
            sim.set_servo_target(top, s3 * area);
        }
    };
    const auto step = [&](bool platens) {
        update_targets(platens);
        sim.step();
        cb.on_step(sim);
    };
    // The platens servo as a pair, on their mean load.
    const auto platens_within = [&] {
        const double target = sim.walls()[top].servo->target_force;
        return std::abs(0.5 * (load(top) + load(bottom)) - target) <= def.tolerance * target;
    };
    // The membrane applies s3 exactly, as a pressure; the cell by its servo.
    const auto lateral_within = [&] {
        return membrane || std::abs(radial_stress() - s3) <= def.tolerance * s3;
    };
    // A step count of the scene, at the intact grains' step `dt0`, paced
    // (TriaxialPacing). Rounded up to a multiple of `multiple`.
    if (!resumed)
        progress.dt0 = sim.dt();
    const double dt0 = progress.dt0;
    const auto paced = [&](std::uint64_t n, std::uint64_t multiple) {
        if (def.pacing == TriaxialPacing::steps)
            return n;
        const double scaled = std::ceil(
            static_cast<double>(n) * dt0 / sim.dt() / static_cast<double>(multiple) - 1e-9);
        return multiple * std::max<std::uint64_t>(1, static_cast<std::uint64_t>(scaled));
    };
    // Steps until every servo has been within tolerance for settle_steps.
    const auto settle = [&](bool platens) {
        // Without the platens' servos the membrane leaves nothing to settle;
        // waiting anyway would only relax settle_steps more (it tripled the
        // steps of each round of splits in shear at 4 MPa).
        if (membrane && !platens)
            return true;
        std::uint64_t good = 0;
        const std::uint64_t enough = paced(def.settle_steps, 1);
        const std::uint64_t most = paced(def.max_settle_steps, 1);
        for (std::uint64_t s = 0; s < most; ++s) {
            step(platens);
            const bool ok = lateral_within() && (!platens || platens_within());
            good = ok ? good + 1 : 0;
            if (good >= enough)
                return true;
        }
        return false;
    };
    // The check/relax loop of paper §2.3, with the boundary held at s3.
    const auto break_and_relax = [&](bool platens) -> std::size_t {
        if (!sim.breakable())
            return 0;
        return sim.break_and_relax([&] {
            const BreakageSettings& b = sim.breakage_settings();
            relax(
                b, paced(b.relax_steps, 1), paced(b.relax_min_steps, 1), [&] { step(platens); },
                [&] { return sim.kinetic_energy(); });
            settle(platens);
        });
    };

    if (resumed) {
        sim.restore(std::move(resume->state));
    } else {
        // 3. Isotropic compression to s3, until the loads are within
        // tolerance and the void ratio has stopped changing.
        const auto void_ratio = [&] { return volume() / solid_volume(sim.particles()) - 1.0; };
        bool settled = settle(true);
        for (std::uint64_t spent = 0; settled && spent < paced(def.max_settle_steps, 1);) {
            const double before = void_ratio();
            const std::uint64_t start = sim.steps();
            settled = settle(true);
            spent += sim.steps() - start;
            if (std::abs(void_ratio() - before) < def.settle_void_ratio)
                break;
        }
        const std::size_t iso_breakages = break_and_relax(true);
        cb.on_stage(
            "isotropic",
            std::string(settled ? "reached" : "did not settle at") + " sigma3 = " + fmt(s3) +
                " Pa: platens " + fmt(load(top) * height() / volume()) + " Pa, " +
                (membrane ? "membrane " : "cell ") + fmt(radial_stress()) + " Pa, void ratio " +
                fmt(void_ratio()) + ", " + std::to_string(iso_breakages) + " breakages, step " +
                std::to_string(sim.steps()) +
                (def.compression_friction
                     ? ", grain friction " + fmt(*def.compression_friction) + " (restored to " +
                           fmt(world.materials.at(def.material).friction) + " for shear)"
                     : std::string()));

        // 4. Shear: bottom platen still, the top one moved one increment at a
        // time, the grains with their own friction again.
        if (const auto compressing = compression_material(world, def))
            sim.reassign_material(*compressing, def.material);
        if (cb.on_shear_start)
            cb.on_shear_start(sim);
        sim.set_servo(bottom, std::nullopt);
        sim.set_servo(top, std::nullopt);
        sim.set_wall_velocity(bottom, {});
        progress.height0 = height();
        progress.volume0 = volume();
        double diameters = 0.0;
        for (double r : sim.particles().radius)
            diameters += 2.0 * r;
        progress.mean_diameter = diameters / static_cast<double>(sim.particles().size());
        if (cb.on_resumable)
            cb.on_resumable(sim, progress);
    }
    const double h0 = progress.height0, v0 = progress.volume0;
    const double density = world.materials.at(def.material).density;

    std::vector<TriaxialRow>& rows = progress.recent;
    const std::size_t dilatancy_window = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::llround(0.005 / def.strain_increment)));
    const std::uint64_t increments =
        static_cast<std::uint64_t>(std::ceil(def.axial_strain_max / def.strain_increment - 1e-9));
    for (std::uint64_t inc = progress.increments + 1; inc <= increments; ++inc) {
        // Triangular speed profile: accelerate, decelerate, stop after exactly
        // one increment of axial strain (for an even number of steps).
        const std::uint64_t n = paced(def.increment_steps, 2);
        const double travel = def.strain_increment * h0;
        const double duration = static_cast<double>(n) * sim.dt();
        const double peak = 2.0 * travel / duration;
        for (std::uint64_t s = 0; s < n; ++s) {
            const double f =
                1.0 - std::abs(2.0 * (static_cast<double>(s) + 0.5) / static_cast<double>(n) - 1.0);
            sim.set_wall_velocity(top, {0, 0, -peak * f});
            step(false);
        }
        sim.set_wall_velocity(top, {});
        break_and_relax(false);

        TriaxialRow row{};
        const double h = height(), v = volume();
        const double area = v / h;
        row.height = h;
        row.volume = v;
        row.axial_strain = (h0 - h) / h0;
        row.volumetric_strain = (v0 - v) / v0;
        row.axial_stress = 0.5 * (load(top) + load(bottom)) / area;
        row.radial_stress = radial_stress();
        row.deviatoric_stress = row.axial_stress - s3;
        row.mean_stress = (row.axial_stress + 2.0 * s3) / 3.0;
        row.void_ratio = v / solid_volume(sim.particles()) - 1.0;
        row.stress_ratio = row.deviatoric_stress / row.mean_stress;
        // Dilatancy d(eps_v)/d(eps_s), eps_s = eps_a - eps_v/3, over the last
        // 0.5 % of axial strain (over less, the change is mostly noise, and a
        // breakage collapse can make d(eps_s) vanish). Undefined (NaN, an
        // empty cell in series.csv) before a window of rows and where
        // d(eps_s) is zero: a 0 would read as neither contracting nor dilating.
        row.dilatancy = std::numeric_limits<double>::quiet_NaN();
        if (rows.size() >= dilatancy_window) {
            const TriaxialRow& back = rows[rows.size() - dilatancy_window];
            const double d_es = (row.axial_strain - row.volumetric_strain / 3.0) -
                                (back.axial_strain - back.volumetric_strain / 3.0);
            if (d_es != 0.0)
                row.dilatancy = (row.volumetric_strain - back.volumetric_strain) / d_es;
        }
        row.particles = sim.particles().size();
        row.breakages = sim.breakages();
        row.originals_broken = sim.originals_broken();
        row.broken_mass_fraction = sim.broken_mass_fraction();
        row.surface_area = sim.particles().surface_area();
        const auto [smallest, largest] =
            std::minmax_element(sim.particles().radius.begin(), sim.particles().radius.end());
        row.size_ratio = *largest / *smallest;
        // I = shear rate x d x sqrt(rho / p'), at the mean speed of the move.
        const double rate = travel / duration / h;
        row.inertial_number = rate * progress.mean_diameter * std::sqrt(density / row.mean_stress);
        row.dt = sim.dt();
        row.time = sim.time();
        row.step = sim.steps();
        rows.push_back(row);
        if (rows.size() > dilatancy_window)
            rows.erase(rows.begin());
        progress.increments = inc;
        cb.on_row(row, sim);
        if (cb.on_resumable)
            cb.on_resumable(sim, progress);
    }
    if (rows.empty())
        return;
    cb.on_stage("shear", "reached axial strain " + fmt(rows.back().axial_strain) +
                             ": q = " + fmt(rows.back().deviatoric_stress) + " Pa, void ratio " +
                             fmt(rows.back().void_ratio) + ", " + std::to_string(sim.breakages()) +
                             " breakages (" + std::to_string(sim.originals_broken()) +
                             " originals)");
}

std::vector<std::string> triaxial_columns() {
    return {"axial_strain",
            "volumetric_strain",
            "deviatoric_stress",
            "mean_stress",
            "void_ratio",
            "stress_ratio",
            "dilatancy",
            "particles",
            "breakages",
            "originals_broken",
            "broken_mass_fraction",
            "surface_area",
            "inertial_number",
            "dt",
            "axial_stress",
            "radial_stress",
            "height",
            "volume",
            "time",
            "step",
            "size_ratio"};
}

std::vector<double> triaxial_values(const TriaxialRow& r) {
    return {r.axial_strain,
            r.volumetric_strain,
            r.deviatoric_stress,
            r.mean_stress,
            r.void_ratio,
            r.stress_ratio,
            r.dilatancy,
            static_cast<double>(r.particles),
            static_cast<double>(r.breakages),
            static_cast<double>(r.originals_broken),
            r.broken_mass_fraction,
            r.surface_area,
            r.inertial_number,
            r.dt,
            r.axial_stress,
            r.radial_stress,
            r.height,
            r.volume,
            r.time,
            static_cast<double>(r.step),
            r.size_ratio};
}

} // namespace crumble
