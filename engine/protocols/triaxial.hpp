#pragma once
// The triaxial test of de Bono & McDowell (2014): a specimen made by radius expansion in a
// rigid cylinder, compressed isotropically to the confining pressure by
// servo platens and a servo boundary, then sheared under strain control: the
// top platen accelerates, decelerates and stops after each strain
// increment, and the breakage check/relax loop runs before the next.

#include "engine/simulation/simulation.hpp"

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace crumble {

enum class TriaxialBoundary { rigid, membrane };

// How the protocol's step counts (a platen move, a relaxation, a settling)
// follow the time step as fragments shrink it. `time`: each count is taken
// at the intact grains' step and scaled by dt0/dt, so a move lasts the same
// physical time and the strain rate stays what the scene asked (the paper's
// "number of timesteps inversely proportional to the timestep"). `steps`:
// the counts stay, so a shorter step shears faster (cheaper, and the
// inertial number grows with the size ratio).
enum class TriaxialPacing { time, steps };

struct TriaxialDef {
    std::int64_t grains = 3350;
    double grain_diameter = 0.004; // m, after expansion
    double height = 0.1, diameter = 0.05;
    double void_ratio = 0.75; // e0: fixed by the three above, checked against them
    TriaxialBoundary boundary = TriaxialBoundary::rigid;
    double confining_pressure = 1e6;
    double strain_increment = 1e-4;
    double axial_strain_max = 0.2;
    std::uint32_t material = 0;          // the grains'
    std::uint64_t increment_steps = 200; // steps of the platen's accelerate-decelerate move
    TriaxialPacing pacing = TriaxialPacing::time;
    double expansion_start = 0.8; // radius of the random packing over the final radius
    // The grains' friction during isotropic compression, restored to the
    // material's before shear: a lower one packs them denser (a common
    // preparation in PFC studies). Unset: the material's throughout.
    std::optional<double> compression_friction;
    std::uint64_t expansion_steps =
        50000;               // over which the radii grow (and, at most, to relax after)
    double tolerance = 0.01; // relative stress error counted as settled
    std::uint64_t settle_steps = 2000;
    // Isotropic compression also waits for the packing to stop creeping:
    // until the void ratio changes by less than this over settle_steps
    // (grains with little friction keep compacting under a settled load).
    double settle_void_ratio = 1e-4;
    std::uint64_t max_settle_steps = 2000000;
    double servo_gain = 0.5, servo_max_speed = 0.05;
    // The membrane (docs/membrane.md).
    int membrane_nodes_around = 0;           // 0: a node spacing of one grain diameter
    double membrane_tension_stiffness = 2e6; // N/m, against uneven stretching
    double membrane_node_mass = 0.0;         // kg; 0 = a tenth of a grain's mass
    double membrane_damping = 0.3;
    double membrane_shear_modulus = 1e9, membrane_poisson = 0.5; // Table 1, of its contacts
    std::uint64_t frame_every = 100; // strain increments between trajectory frames
};

// One row of the series: the state after a strain increment (and its
// breakage loop).
struct TriaxialRow {
    double axial_strain, volumetric_strain, deviatoric_stress, mean_stress, void_ratio,
        stress_ratio, dilatancy;
    std::size_t particles;
    std::uint64_t breakages, originals_broken;
    double broken_mass_fraction, surface_area, inertial_number, dt;
    double size_ratio; // largest over smallest particle diameter
    double axial_stress, radial_stress, height, volume, time;
    std::uint64_t step;
};

// The packing the test starts from, made by radius expansion. A resumed
// test makes its Simulation from it again, so that whatever the engine
// derives from the first particles (the skin, the domain) is the same.
struct TriaxialSpecimen {
    Vec3Column position;
    std::vector<double> radius;
    std::vector<std::uint32_t> material;
    double max_overlap_ratio = 0.0; // the largest overlap left by the expansion
};

// Where the shear stands between two strain increments: with the
// simulation's state, all a checkpoint needs to continue the test.
struct TriaxialProgress {
    TriaxialSpecimen specimen;
    std::uint64_t increments = 0; // done
    // At the start of shear: the strains' references, the intact grains'
    // step (pacing), the mean diameter (inertial number).
    double height0 = 0.0, volume0 = 0.0, dt0 = 0.0, mean_diameter = 0.0;
    std::vector<TriaxialRow> recent; // the last rows, as far back as the dilatancy reads
};

struct TriaxialResume {
    SimulationState state;
    TriaxialProgress progress;
};

struct TriaxialCallbacks {
    std::function<void(const std::string& stage, const std::string& report)> on_stage;
    std::function<void(Simulation&)>
        on_shear_start; // the specimen, compressed, before any increment
    std::function<void(const TriaxialRow&, Simulation&)> on_row;
    std::function<void(const Simulation&)> on_step;
    // At the start of shear and after each increment's row: a point that a
    // checkpoint can continue from.
    std::function<void(const Simulation&, const TriaxialProgress&)> on_resumable;
};

// Throws InputError if the definition cannot be run on `world` (called
// before any output is written).
void check_triaxial(const WorldDef& world, const TriaxialDef& def);

// Runs the whole test on `world` (materials, breakage, seed; its particles
// and walls must be empty: the protocol makes them), or the rest of it from
// `resume`, with the same bits as a test never stopped.
void run_triaxial(const WorldDef& world, const TriaxialDef& def, const TriaxialCallbacks& callbacks,
                  std::optional<TriaxialResume> resume = std::nullopt);

// The column names of TriaxialRow, in order, as series.csv writes them.
std::vector<std::string> triaxial_columns();
std::vector<double> triaxial_values(const TriaxialRow& row);

} // namespace crumble
