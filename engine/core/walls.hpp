#pragma once
// Rigid walls: infinite planes and finite cylinders (particles inside). Each
// moves with a prescribed velocity and reports the total force it receives.

#include "kernels/vec3.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace crumble {

enum class WallKind { plane, cylinder };

// A wall that moves to hold a target load (a plane along its normal, a
// cylinder by changing its radius): each step
// its speed is gain x (target - load) / (k dt), k the summed tangent
// stiffness of its contacts, so that a rigid packing would close the load
// error by `gain` of itself per step (stable for gain < 1; a packing that
// gives way is softer still). The speed is bounded so that the wall cannot
// outrun the neighbour list's skin nor shock the packing.
struct WallServo {
    double target_force = 0.0; // N, the summed normal force of the wall's contacts
    double gain = 0.5;
    double max_speed = 0.05; // m/s
    // Two opposed platens servo as a pair: each on the mean load and mean
    // stiffness of both, so they close on the specimen at one speed. Apart,
    // a compressed specimen can drift along the axis with both platens at
    // once: each holds its own error (one load above target, one below)
    // against the grains' local damping, which opposes the drift, and
    // neither error ever closes. -1: no partner.
    std::int64_t paired_with = -1;
};

inline double servo_speed(const WallServo& s, double load, double stiffness, double dt) {
    const double error = s.target_force - load;
    const double v = stiffness > 0.0 ? s.gain * error / (stiffness * dt)
                                     : (error > 0.0 ? s.max_speed : -s.max_speed);
    return std::clamp(v, -s.max_speed, s.max_speed);
}

struct WallDef {
    std::string name;
    WallKind kind = WallKind::plane;
    std::uint32_t material = 0;
    Vec3 point;                   // plane: a point on it; cylinder: centre of its base
    Vec3 normal{0, 0, 1};         // plane: unit normal towards the particles; cylinder: unit axis
    double radius = 0.0;          // cylinder
    double height = 0.0;          // cylinder: extent along the axis from `point`
    Vec3 velocity;                // prescribed translation, m/s (a plane's servo sets it)
    double radial_velocity = 0.0; // cylinder: dR/dt, m/s (its servo sets it)
    std::optional<WallServo> servo;
};

// How a sphere lies against a wall.
struct WallTouch {
    double gap = 0.0; // distance from the sphere's surface to the wall (negative = overlap)
    Vec3 normal;      // unit, from the wall towards the sphere centre
};

inline Vec3 any_perpendicular(Vec3 axis) {
    const Vec3 helper = std::abs(axis.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    const Vec3 p = cross(axis, helper);
    return (1.0 / norm(p)) * p;
}

// Signed gap between a sphere and a wall. False when the centre lies beyond a
// cylinder's ends by more than `end_margin` (the broad phase passes its skin,
// so that a sphere about to slide past an end is already listed).
inline bool wall_touch(const WallDef& w, Vec3 centre, double radius, double end_margin,
                       WallTouch& out) {
    if (w.kind == WallKind::plane) {
        out.normal = w.normal;
        out.gap = dot(centre - w.point, w.normal) - radius;
        return true;
    }
    const Vec3 rel = centre - w.point;
    const double along = dot(rel, w.normal);
    if (along < -end_margin || along > w.height + end_margin)
        return false;
    const Vec3 radial = rel - along * w.normal;
    const double r = norm(radial);
    // On the axis every direction is as far from the mantle; any will do.
    const Vec3 outward = r > 0.0 ? (1.0 / r) * radial : any_perpendicular(w.normal);
    out.normal = -outward;
    out.gap = w.radius - r - radius;
    return true;
}

} // namespace crumble
