#pragma once
// Materials by name and the per-pair contact constants precomputed from them.

#include "engine/core/contact_laws.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

namespace crumble {

// Explicit values for one pair of materials, overriding the mixing rules.
struct PairDef {
    std::uint32_t a = 0, b = 0;
    std::optional<double> friction;
    std::optional<double> restitution;
};

class MaterialTable {
public:
    MaterialTable() = default;
    // Throws InputError when the materials do not share one contact law.
    MaterialTable(std::vector<MaterialDef> materials, const std::vector<PairDef>& pairs);

    // The scene's contact law, an index in ContactLaws (with_law).
    std::uint32_t law() const { return law_; }
    template <class Law>
    const typename Law::Constants& pair(std::uint32_t a, std::uint32_t b) const {
        return std::get<std::vector<typename Law::Constants>>(pairs_)[a * materials_.size() + b];
    }
    const MaterialDef& material(std::uint32_t m) const { return materials_[m]; }
    std::size_t size() const { return materials_.size(); }
    // Local (PFC) damping coefficient of particles of this material; 0 if none.
    double local_damping(std::uint32_t m) const { return local_[m]; }
    bool any_friction() const { return any_friction_; }
    // A pair damps viscously (restitution below 1): only then does a law
    // read a contact's reduced mass.
    bool any_viscous_damping() const { return any_viscous_; }
    bool any_local_damping() const;
    // The time scale that run.dt_fraction multiplies, of a particle of this
    // material, radius, density and mass (the law's critical_step).
    double critical_step(std::uint32_t m, double radius, double density, double mass) const;

private:
    template <class Laws> struct PairTables;
    template <class... Law> struct PairTables<std::tuple<Law...>> {
        using type = std::tuple<std::vector<typename Law::Constants>...>;
    };

    std::vector<MaterialDef> materials_;
    std::uint32_t law_ = 0;
    // Only the scene's law's table is filled: n x n pairs.
    PairTables<ContactLaws>::type pairs_;
    std::vector<double> local_;
    bool any_friction_ = false, any_viscous_ = false;
};

} // namespace crumble
