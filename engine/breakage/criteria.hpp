#pragma once
// Breakage criteria (breakage.criterion): what a particle's Weibull
// strength is compared with, taken from the step's contact loads, and the
// line its two fragments take. A criterion is a struct of static members:
//   id                      its BreakageCriterion (engine/breakage/event.hpp)
//   name                    the scene's breakage.criterion = "..."
//   needs_largest_contacts  whether it reads CriterionLoads::largest
//   measure(loads, i)       Pa, compared with particle i's strength
//   split_direction(loads, i)  the unit line from one fragment to the other
// and is registered in BreakageCriteria below (docs/architecture.md,
// "Adding a breakage criterion").

#include "engine/breakage/event.hpp"
#include "engine/core/particles.hpp"
#include "engine/core/registry.hpp"
#include "engine/core/stress.hpp"

#include <cmath>
#include <string>
#include <tuple>
#include <vector>

namespace crumble {

// Each particle's largest normal contact force (with grains, walls and the
// membrane) and that contact's normal.
struct LargestContacts {
    std::vector<double> force; // N, positive in compression
    std::vector<Vec3> normal;
};

// What a criterion reads: the particles, their average stress current, and
// their largest contacts when it asks for them.
struct CriterionLoads {
    const Particles& particles;
    const LargestContacts& largest;
};

// The octahedral shear stress q of the particle's average stress (de Bono &
// McDowell 2014, Eq. 1): between platens q = 0.900 F/d^2. It splits along
// its minor principal stress.
struct OctahedralShear {
    static constexpr BreakageCriterion id = BreakageCriterion::octahedral_shear;
    static constexpr const char* name = "octahedral_shear";
    static constexpr bool needs_largest_contacts = false;
    static double measure(const CriterionLoads& loads, std::size_t i) {
        return loads.particles.octahedral_shear[i];
    }
    static Vec3 split_direction(const CriterionLoads& loads, std::size_t i) {
        return principal_stresses(loads.particles, i).direction[2];
    }
};

// The largest normal contact force over d^2. Of the four criteria de Bono &
// McDowell (Geotechnique 2016) compared, only this one gave the behaviour
// seen in experiments. The grain splits along that force's line, its
// fragments side by side across it: the minor principal direction, taken
// square to the force.
struct MaxContactForce {
    static constexpr BreakageCriterion id = BreakageCriterion::max_contact_force;
    static constexpr const char* name = "max_contact_force";
    static constexpr bool needs_largest_contacts = true;
    static double measure(const CriterionLoads& loads, std::size_t i) {
        const double r = loads.particles.radius[i];
        return loads.largest.force[i] / (4.0 * r * r);
    }
    static Vec3 split_direction(const CriterionLoads& loads, std::size_t i) {
        const Vec3 minor = principal_stresses(loads.particles, i).direction[2];
        const Vec3 n = loads.largest.normal[i];
        Vec3 across = minor - dot(minor, n) * n;
        if (norm(across) < 1e-6) // the minor direction along the force: any square to it
            across = cross(n, std::abs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0});
        return (1.0 / norm(across)) * across;
    }
};

// BreakageCriterion indexes this list.
using BreakageCriteria = std::tuple<OctahedralShear, MaxContactForce>;
constexpr std::uint32_t breakage_criterion_count = std::tuple_size_v<BreakageCriteria>;

template <class Body> decltype(auto) with_criterion(BreakageCriterion c, Body&& body) {
    return with_entry<BreakageCriteria>(static_cast<std::size_t>(c), std::forward<Body>(body));
}

inline const char* criterion_name(BreakageCriterion c) {
    return with_criterion(c, []<class C>() { return C::name; });
}

// The criteria's scene names, in index order.
inline std::vector<std::string> criterion_names() {
    return entry_names<BreakageCriteria>();
}

static_assert(entry_index<BreakageCriteria, OctahedralShear>() ==
              static_cast<std::uint32_t>(OctahedralShear::id));
static_assert(entry_index<BreakageCriteria, MaxContactForce>() ==
              static_cast<std::uint32_t>(MaxContactForce::id));

} // namespace crumble
