#include "engine/materials.hpp"

#include <cmath>
#include <utility>

namespace crumble {

MaterialTable::MaterialTable(std::vector<MaterialDef> materials, const std::vector<PairDef>& pairs)
    : materials_(std::move(materials)) {
    const std::size_t n = materials_.size();
    pairs_.resize(n * n);
    local_.resize(n);
    for (std::size_t m = 0; m < n; ++m)
        local_[m] = materials_[m].damping == Damping::local ? materials_[m].local_damping : 0.0;

    for (std::size_t a = 0; a < n; ++a) {
        for (std::size_t b = 0; b < n; ++b) {
            const MaterialDef& ma = materials_[a];
            const MaterialDef& mb = materials_[b];
            ContactConstants c;
            c.e_star = 1.0 / ((1.0 - ma.poisson * ma.poisson) / ma.youngs_modulus() +
                              (1.0 - mb.poisson * mb.poisson) / mb.youngs_modulus());
            c.g_star = 1.0 / (2.0 * (2.0 - ma.poisson) * (1.0 + ma.poisson) / ma.youngs_modulus() +
                              2.0 * (2.0 - mb.poisson) * (1.0 + mb.poisson) / mb.youngs_modulus());
            // Mixing rules (documented in docs/scenes.md): the smaller friction,
            // and viscous damping when either side asks for it, with the mean of
            // the restitution coefficients of the viscous sides.
            c.friction = std::min(ma.friction, mb.friction);
            std::optional<double> e;
            const bool va = ma.damping == Damping::viscous, vb = mb.damping == Damping::viscous;
            if (va && vb)
                e = 0.5 * (ma.restitution + mb.restitution);
            else if (va)
                e = ma.restitution;
            else if (vb)
                e = mb.restitution;
            for (const PairDef& p : pairs) {
                if ((p.a == a && p.b == b) || (p.a == b && p.b == a)) {
                    if (p.friction)
                        c.friction = *p.friction;
                    if (p.restitution)
                        e = p.restitution;
                }
            }
            c.viscous = e && *e < 1.0 ? viscous_factor(*e) : 0.0;
            pairs_[a * n + b] = c;
        }
    }
}

bool MaterialTable::any_friction() const {
    for (const auto& c : pairs_)
        if (c.friction > 0.0)
            return true;
    return false;
}

bool MaterialTable::any_local_damping() const {
    for (double a : local_)
        if (a > 0.0)
            return true;
    return false;
}

double rayleigh_time(double radius, double density, double shear_modulus, double poisson) {
    const double pi = 3.14159265358979323846;
    return pi * radius * std::sqrt(density / shear_modulus) / (0.1631 * poisson + 0.8766);
}

} // namespace crumble
