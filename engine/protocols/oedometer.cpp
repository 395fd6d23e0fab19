#include "engine/protocols/oedometer.hpp"

#include "engine/core/errors.hpp"

#include <cmath>

namespace crumble {

void run_oedometer(Simulation& sim, const OedometerDef& def,
                   const std::function<void(const OedometerStage&)>& on_stage,
                   const std::function<void()>& on_step, std::size_t first_stage) {
    const std::size_t platen = sim.wall_index(def.platen);
    const std::size_t base = sim.wall_index(def.base);
    if (!sim.walls()[platen].servo)
        throw InputError("oedometer.platen: wall '" + def.platen +
                         "' has no servo (give it servo_stress)");
    if (sim.breakable())
        sim.set_automatic_breakage(false);

    const auto load = [&] { return sim.wall_loads()[platen].normal_load; };
    // Steps until the load has stayed within tolerance for settle_steps steps.
    const auto settle = [&](double target) {
        std::uint64_t within = 0;
        for (std::uint64_t s = 0; s < def.max_stage_steps; ++s) {
            sim.step();
            on_step();
            within = std::abs(load() - target) <= def.tolerance * target ? within + 1 : 0;
            if (within >= def.settle_steps)
                return true;
        }
        return false;
    };

    for (std::size_t k = first_stage; k < def.stresses.size(); ++k) {
        const double stress = def.stresses[k];
        const double target = stress * def.area;
        sim.set_servo_target(platen, target);
        bool settled = settle(target);
        if (sim.breakable())
            sim.break_and_relax([&] {
                const BreakageSettings& b = sim.breakage_settings();
                relax(
                    b, b.relax_steps, b.relax_min_steps,
                    [&] {
                        sim.step();
                        on_step();
                    },
                    [&] { return sim.kinetic_energy(); });
                settled = settle(target) && settled;
            });
        double solid = 0.0;
        for (double r : sim.particles().radius)
            solid += sphere_volume(r);
        OedometerStage st;
        st.stage = k;
        st.target_stress = stress;
        st.stress = load() / def.area;
        st.height =
            dot(sim.walls()[platen].point - sim.walls()[base].point, sim.walls()[base].normal);
        st.void_ratio = def.area * st.height / solid - 1.0;
        st.settled = settled;
        st.particles = sim.particles().size();
        st.breakages = sim.breakages();
        st.originals_broken = sim.originals_broken();
        st.broken_mass_fraction = sim.broken_mass_fraction();
        st.surface_area = sim.particles().surface_area();
        st.steps = sim.steps();
        st.time = sim.time();
        st.dt = sim.dt();
        on_stage(st);
    }
}

std::vector<std::string> oedometer_columns() {
    return {"stage",
            "target_stress",
            "vertical_stress",
            "height",
            "void_ratio",
            "settled",
            "particles",
            "breakages",
            "originals_broken",
            "broken_mass_fraction",
            "surface_area",
            "step",
            "time",
            "dt"};
}

std::vector<double> oedometer_values(const OedometerStage& st) {
    return {static_cast<double>(st.stage),
            st.target_stress,
            st.stress,
            st.height,
            st.void_ratio,
            st.settled ? 1.0 : 0.0,
            static_cast<double>(st.particles),
            static_cast<double>(st.breakages),
            static_cast<double>(st.originals_broken),
            st.broken_mass_fraction,
            st.surface_area,
            static_cast<double>(st.steps),
            st.time,
            st.dt};
}

} // namespace crumble
