#pragma once
// Instability detection (docs/stability.md): the run stops, with one line
// naming the particle, the step, the time and the value, on
//   - a position, velocity, force (spin, torque) that is not finite;
//   - a particle centre outside the domain box, behind a plane wall, or
//     outside a cylinder (through the lateral boundary);
//   - a particle out of the flexible membrane and not held by it;
//   - a contact overlap above `max_overlap` of the smaller radius;
//   - mechanical energy grown beyond what the walls and gravity put in.
// The checks are O(N + contacts) and run every `check_every` steps and
// before anything is written (frames, series rows, checkpoints), so no
// output holds a state that failed them.

#include "engine/core/forces.hpp"
#include "kernels/vec3.hpp"

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace crumble {

class Simulation;

struct DomainBox {
    Vec3 lo, hi;
};

struct StabilitySettings {
    std::uint64_t check_every = 100; // steps between checks; 0 = only before outputs
    // Of the smaller radius; 0 = no limit. Empty: 1 in unbreakable scenes,
    // none in breakable ones, where fragments are born inside their
    // parent's neighbours' fragments (up to 1.65 of the radius measured).
    std::optional<double> max_overlap;
    double energy_tolerance = 0.1;   // of the energy scale (stability.cpp); 0 = no check
    std::optional<DomainBox> domain; // empty: default_domain()
    // Lets run.dt (or dt_fraction) exceed the Rayleigh time, for stability
    // studies: the run-time checks are then the only guard.
    bool allow_dt_above_rayleigh = false;
};

enum class InstabilityKind {
    not_finite,
    left_domain,
    through_wall,
    out_of_membrane,
    overlap,
    energy
};

struct Instability {
    InstabilityKind kind;
    std::uint64_t particle = 0; // stable id
    std::uint64_t step = 0;
    double time = 0.0;
    double value = 0.0;  // what failed: the coordinate, overlap ratio, energy excess
    double limit = 0.0;  // what it was held to
    std::string message; // one line, complete
};

const char* to_string(InstabilityKind kind);

struct InstabilityError : std::runtime_error {
    explicit InstabilityError(Instability i) : std::runtime_error(i.message), what_happened(i) {}
    Instability what_happened;
};

// The box a particle centre must stay in when the scene gives none: the
// bounds of the particles and cylinders at the start, grown on every side by
// their largest extent plus ten largest diameters.
DomainBox default_domain(const Particles& particles, const std::vector<WallDef>& walls);

// The energy balance since the last reference state (the start, or the last
// discontinuous change: breakage, radius scaling, a stop). Kept with the
// checkpoint so a resumed run checks what the uninterrupted one would.
struct EnergyBudget {
    double reference = 0.0;        // mechanical energy at the reference state, J
    double reference_stored = 0.0; // its kinetic + elastic part, J
    double reference_gravitational = 0.0;
    double work = 0.0;           // done on the particles by walls and fixed particles since, J
    double work_magnitude = 0.0; // the same with every step's contribution taken positive, J
};

class StabilityMonitor {
public:
    StabilityMonitor() = default;
    StabilityMonitor(StabilitySettings settings, DomainBox domain)
        : settings_(std::move(settings)), domain_(domain) {}

    const StabilitySettings& settings() const { return settings_; }
    const DomainBox& domain() const { return domain_; }
    bool check_due(std::uint64_t step) const {
        return settings_.check_every > 0 && step % settings_.check_every == 0;
    }

    // Makes the current state the energy reference.
    void rebase(const Simulation& sim);
    // Around each step: the work the boundaries do, by the trapezoidal rule
    // over the loads before and after it.
    void begin_step(const Simulation& sim);
    void end_step(const Simulation& sim);
    // Throws InstabilityError on the first failed check; the energy
    // balance only with `energy`.
    void check(const Simulation& sim, bool energy = true) const;
    // The position checks alone (finite, inside the domain), before a
    // neighbour-list rebuild, whose grid a runaway particle would blow up.
    void check_positions(const Simulation& sim) const;

    const EnergyBudget& budget() const { return budget_; }
    void set_budget(const EnergyBudget& b) { budget_ = b; }

private:
    double boundary_power(const Simulation& sim, const std::vector<WallLoad>& loads) const;

    StabilitySettings settings_;
    DomainBox domain_;
    EnergyBudget budget_;
    std::vector<WallLoad> loads_before_;
    double fixed_power_before_ = 0.0;
};

} // namespace crumble
