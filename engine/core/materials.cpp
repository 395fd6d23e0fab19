#include "engine/core/materials.hpp"

#include "engine/core/errors.hpp"

#include <utility>

namespace crumble {

MaterialTable::MaterialTable(std::vector<MaterialDef> materials, const std::vector<PairDef>& pairs)
    : materials_(std::move(materials)) {
    const std::size_t n = materials_.size();
    local_.resize(n);
    for (std::size_t m = 0; m < n; ++m)
        local_[m] = materials_[m].damping == Damping::local ? materials_[m].local_damping : 0.0;
    if (n == 0)
        return;
    law_ = materials_[0].law;
    const std::vector<std::string> names = contact_law_names();
    for (const MaterialDef& m : materials_)
        if (m.law != law_)
            throw InputError("material '" + m.name + "' takes law = \"" + names.at(m.law) +
                             "\" and material '" + materials_[0].name + "' law = \"" +
                             names.at(law_) + "\": the materials of a scene share one contact law");

    with_law(law_, [&]<class Law>() {
        auto& table = std::get<std::vector<typename Law::Constants>>(pairs_);
        table.resize(n * n);
        for (std::size_t a = 0; a < n; ++a) {
            for (std::size_t b = 0; b < n; ++b) {
                const MaterialDef& ma = materials_[a];
                const MaterialDef& mb = materials_[b];
                // Mixing rules (documented in docs/scenes.md): the smaller
                // friction, and viscous damping when either side asks for it,
                // with the mean of the restitution coefficients of the viscous
                // sides.
                std::optional<double> e;
                const bool va = ma.damping == Damping::viscous, vb = mb.damping == Damping::viscous;
                if (va && vb)
                    e = 0.5 * (ma.restitution + mb.restitution);
                else if (va)
                    e = ma.restitution;
                else if (vb)
                    e = mb.restitution;
                std::optional<double> friction;
                for (const PairDef& p : pairs) {
                    if ((p.a == a && p.b == b) || (p.a == b && p.b == a)) {
                        if (p.friction)
                            friction = p.friction;
                        if (p.restitution)
                            e = p.restitution;
                    }
                }
                typename Law::Constants c = Law::pair(ma, mb, e);
                if (friction)
                    c.friction = *friction;
                any_friction_ = any_friction_ || c.friction > 0.0;
                any_viscous_ = any_viscous_ || (e && *e < 1.0);
                table[a * n + b] = c;
            }
        }
    });
}

bool MaterialTable::any_local_damping() const {
    for (double a : local_)
        if (a > 0.0)
            return true;
    return false;
}

double MaterialTable::critical_step(std::uint32_t m, double radius, double density,
                                    double mass) const {
    return with_law(law_, [&]<class Law>() {
        return Law::critical_step(materials_[m], radius, density, mass);
    });
}

} // namespace crumble
