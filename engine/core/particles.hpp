#pragma once
// Structure-of-arrays particle storage. Hot columns (what the step kernels
// read and write) come first; cold ones (identity, material) after. Optional
// columns are empty vectors unless the scene needs them: `has_spin()` and
// `has_stress()` say which exist.

#include "kernels/vec3.hpp"

#include <cstddef>
#include <cstdint>
#include <numbers>
#include <vector>

namespace crumble {

inline double sphere_volume(double r) {
    return 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

struct Vec3Column {
    std::vector<double> x, y, z;

    void resize(std::size_t n, double value = 0.0) {
        x.assign(n, value), y.assign(n, value), z.assign(n, value);
    }
    void clear() { x.clear(), y.clear(), z.clear(); }
    bool empty() const { return x.empty(); }
    Vec3 get(std::size_t i) const { return {x[i], y[i], z[i]}; }
    void set(std::size_t i, Vec3 v) { x[i] = v.x, y[i] = v.y, z[i] = v.z; }
    void add(std::size_t i, Vec3 v) { x[i] += v.x, y[i] += v.y, z[i] += v.z; }
    void push_back(Vec3 v) { x.push_back(v.x), y.push_back(v.y), z.push_back(v.z); }
    void push_copy(std::size_t i) {
        if (!empty())
            push_back(get(i));
    }
};

// Reorders a column: entry k becomes the old entry from[k].
template <class T>
void permute_column(std::vector<T>& column, const std::vector<std::uint32_t>& from,
                    std::vector<T>& scratch) {
    if (column.empty())
        return;
    scratch.resize(column.size());
    for (std::size_t k = 0; k < from.size(); ++k)
        scratch[k] = column[from[k]];
    column.swap(scratch);
}

// Symmetric 3x3 tensors as six columns.
struct SymTensorColumn {
    std::vector<double> xx, yy, zz, xy, xz, yz;

    void resize(std::size_t n) {
        for (auto* c : {&xx, &yy, &zz, &xy, &xz, &yz})
            c->assign(n, 0.0);
    }
    bool empty() const { return xx.empty(); }
    void push_copy(std::size_t i) {
        for (auto* c : {&xx, &yy, &zz, &xy, &xz, &yz})
            if (!c->empty())
                c->push_back((*c)[i]);
    }
};

// Parent of an original grain (one that no breakage made).
inline constexpr std::uint64_t no_parent = ~std::uint64_t{0};

enum ParticleFlag : std::uint8_t {
    // Moves with its prescribed velocity, feels no force (inverse mass 0).
    flag_fixed = 1,
};

struct Particles {
    // Hot: read and written every step.
    Vec3Column position; // double: see docs/architecture.md (precision)
    Vec3Column velocity;
    Vec3Column force;
    Vec3Column spin;   // only when some contact has friction, or spin is output
    Vec3Column torque; // with spin
    std::vector<double> radius;
    std::vector<double> inv_mass;    // 0 for fixed particles
    std::vector<double> inv_inertia; // with spin; 0 for fixed particles

    // Warm: read by contacts and diagnostics.
    std::vector<double> mass;
    std::vector<std::uint32_t> material;

    // Cold: identity.
    std::vector<std::uint64_t> id; // stable across storage order changes
    std::vector<std::uint8_t> flags;

    // Breakable scenes only: lineage and strength.
    std::vector<std::uint64_t> parent;     // id of the particle it split from, or no_parent
    std::vector<std::uint32_t> generation; // 0 for original grains
    std::vector<double> strength;          // octahedral shear stress at which it breaks, Pa

    // Optional outputs of the stress stage.
    SymTensorColumn stress;               // average stress, compression positive
    std::vector<double> octahedral_shear; // q

    std::size_t size() const { return radius.size(); }

    // Appends a copy of particle i to every column the scene has: the one
    // place that must know them all when storage grows (breakage).
    void push_copy(std::size_t i) {
        for (Vec3Column* c : {&position, &velocity, &force, &spin, &torque})
            c->push_copy(i);
        const auto copy = [i](auto& column) {
            if (!column.empty())
                column.push_back(column[i]);
        };
        copy(radius), copy(inv_mass), copy(inv_inertia), copy(mass), copy(material);
        copy(id), copy(flags), copy(parent), copy(generation), copy(strength);
        copy(octahedral_shear);
        stress.push_copy(i);
    }
    // Reorders the storage (every column): particle k becomes the old
    // particle from[k]. Ids go with their particles.
    void permute(const std::vector<std::uint32_t>& from) {
        std::vector<double> d;
        for (Vec3Column* c : {&position, &velocity, &force, &spin, &torque})
            permute_column(c->x, from, d), permute_column(c->y, from, d),
                permute_column(c->z, from, d);
        for (auto* c : {&radius, &inv_mass, &inv_inertia, &mass, &strength, &octahedral_shear})
            permute_column(*c, from, d);
        for (auto* c : {&stress.xx, &stress.yy, &stress.zz, &stress.xy, &stress.xz, &stress.yz})
            permute_column(*c, from, d);
        std::vector<std::uint64_t> u64;
        permute_column(id, from, u64), permute_column(parent, from, u64);
        std::vector<std::uint32_t> u32;
        permute_column(material, from, u32), permute_column(generation, from, u32);
        std::vector<std::uint8_t> u8;
        permute_column(flags, from, u8);
    }
    bool has_spin() const { return !spin.empty(); }
    bool has_stress() const { return !stress.empty(); }
    bool has_lineage() const { return !parent.empty(); }
};

} // namespace crumble
