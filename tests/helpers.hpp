#pragma once
// Shared by the tests: building a simulation from scene text, and the Hertz
// theory the impact tests compare against.

#include "engine/simulation/simulation.hpp"
#include "io/scene.hpp"

#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>

namespace crumble::test {

inline std::unique_ptr<Simulation> simulation_from(const std::string& toml,
                                                   const std::vector<std::string>& overrides = {}) {
    const Scene scene = parse_scene(toml, "test.toml", ".", overrides);
    return std::make_unique<Simulation>(scene.world);
}

// A number in TOML without loss (std::to_string keeps six decimals).
inline std::string num(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    const std::string t = s.str();
    return t.find_first_of(".e") == std::string::npos ? t + ".0" : t;
}

// A material block in TOML, sand of Table 1 by default.
inline std::string material(const std::string& name, const std::string& damping = "none",
                            double restitution = 0.5, double friction = 0.0) {
    return "[material." + name + "]\nshear_modulus = 28e9\npoisson = 0.25\ndensity = 2650.0\n" +
           "friction = " + num(friction) + "\ndamping = \"" + damping +
           "\"\nrestitution = " + num(restitution) + "\n";
}

inline double sphere_mass(double r, double density = 2650.0) {
    return density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

// Hertz impact at relative speed v (Johnson, Contact Mechanics, §11.4).
struct HertzImpact {
    double max_overlap, max_force, duration;
};
inline HertzImpact hertz_impact(double e_star, double r_eff, double m_eff, double v) {
    const double d = std::pow(15.0 * m_eff * v * v / (16.0 * e_star * std::sqrt(r_eff)), 0.4);
    // t_c = 2 delta_max / v * integral_0^1 (1 - x^(5/2))^(-1/2) dx = 2.94326 delta_max / v
    return {d, 4.0 / 3.0 * e_star * std::sqrt(r_eff) * std::pow(d, 1.5), 2.94326 * d / v};
}

// E* of two bodies of sand (E = 2G(1 + nu)).
inline double sand_e_star() {
    const double e = 2.0 * 28e9 * 1.25;
    return 1.0 / (2.0 * (1.0 - 0.25 * 0.25) / e);
}

// A pre-stressed frictional lattice of weak grains under a servo platen,
// with gravity: breakage, springs, spin, stress and a moving wall (the
// checkpoint and golden tests).
inline std::string crushing_lattice() {
    const double a = 0.003996, o = 0.002 - 2e-6, top = 3 * a + 2 * o;
    return "[run]\nduration = 1.0\nseed = 3\ngravity = [0.0, 0.0, -9.81]\n" +
           material("sand", "local", 0.5, 0.5) +
           "[breakage]\nq0 = 2e5\ncheck_every = 50\n"
           "[[lattice]]\nmaterial = \"sand\"\nradius = 0.002\norigin = [" +
           num(o) + ", " + num(o) + ", " + num(o) + "]\nspacing = " + num(a) +
           "\ncount = [3, 3, 4]\nrandom_speed = 0.01\n"
           "[[wall]]\nname = \"base\"\nkind = \"plane\"\nmaterial = \"sand\"\n"
           "normal = [0.0, 0.0, 1.0]\n"
           "[[wall]]\nname = \"platen\"\nkind = \"plane\"\nmaterial = \"sand\"\npoint = [0.0, "
           "0.0, " +
           num(top) +
           "]\nnormal = [0.0, 0.0, -1.0]\nservo_force = 3000.0\nservo_max_speed = 0.5\n"
           "[[wall]]\nname = \"cell\"\nkind = \"cylinder\"\nmaterial = \"sand\"\npoint = [" +
           num(1.5 * a) + ", " + num(1.5 * a) + ", 0.0]\nradius = 0.02\nheight = 0.05\n";
}

} // namespace crumble::test
