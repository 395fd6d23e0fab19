#pragma once
// Materials by name and the per-pair contact constants precomputed from them.

#include "kernels/hertz_mindlin.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace crumble {

enum class Damping { none, viscous, local };

struct MaterialDef {
    std::string name;
    double shear_modulus = 0.0; // G, Pa
    double poisson = 0.0;       // nu
    double density = 0.0;       // kg/m^3
    double friction = 0.0;      // mu
    Damping damping = Damping::none;
    double restitution = 0.5;   // e, for viscous damping
    double local_damping = 0.7; // alpha, for local damping

    double youngs_modulus() const { return 2.0 * shear_modulus * (1.0 + poisson); }
};

// Explicit values for one pair of materials, overriding the mixing rules.
struct PairDef {
    std::uint32_t a = 0, b = 0;
    std::optional<double> friction;
    std::optional<double> restitution;
};

class MaterialTable {
public:
    MaterialTable() = default;
    MaterialTable(std::vector<MaterialDef> materials, const std::vector<PairDef>& pairs);

    const ContactConstants& pair(std::uint32_t a, std::uint32_t b) const {
        return pairs_[a * materials_.size() + b];
    }
    const MaterialDef& material(std::uint32_t m) const { return materials_[m]; }
    std::size_t size() const { return materials_.size(); }
    // Local (PFC) damping coefficient of particles of this material; 0 if none.
    double local_damping(std::uint32_t m) const { return local_[m]; }
    bool any_friction() const;
    bool any_local_damping() const;

private:
    std::vector<MaterialDef> materials_;
    std::vector<ContactConstants> pairs_;
    std::vector<double> local_;
};

// Rayleigh time of a sphere: pi R sqrt(rho/G) / (0.1631 nu + 0.8766).
double rayleigh_time(double radius, double density, double shear_modulus, double poisson);

} // namespace crumble
