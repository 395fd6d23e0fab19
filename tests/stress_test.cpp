// Particle stress: the platen check of paper Eq. 2, isotropic loading, and
// the eigen solver against the invariant form of q.

#include "engine/core/stress.hpp"
#include "helpers.hpp"

#include <catch2/catch.hpp>

using namespace crumble;
using namespace crumble::test;

namespace {

std::string wall(const std::string& name, const std::string& point, const std::string& normal) {
    return "[[wall]]\nname = \"" + name +
           "\"\nkind = \"plane\"\nmaterial = \"sand\"\npoint = " + point + "\nnormal = " + normal +
           "\n";
}

std::string squeezed_sphere(double d, double overlap, bool three_axes) {
    const double r = 0.5 * d, h = d - overlap; // platens a little closer than the diameter
    const std::string lo = "0.0", hi = num(h);
    std::string s =
        "[run]\nduration = 1.0\n" + material("sand") +
        "[output]\nfields = [\"q\"]\n[[particle]]\nmaterial = \"sand\"\nradius = " + num(r) +
        "\nposition = [" + num(h / 2) + ", " + num(h / 2) + ", " + num(h / 2) + "]\n";
    s +=
        wall("bottom", "[0,0," + lo + "]", "[0,0,1]") + wall("top", "[0,0," + hi + "]", "[0,0,-1]");
    if (three_axes) {
        s += wall("x0", "[" + lo + ",0,0]", "[1,0,0]") + wall("x1", "[" + hi + ",0,0]", "[-1,0,0]");
        s += wall("y0", "[0," + lo + ",0]", "[0,1,0]") + wall("y1", "[0," + hi + ",0]", "[0,-1,0]");
    }
    return s;
}

} // namespace

TEST_CASE("A sphere between two platens has q = 0.900 F / d^2", "[stress]") {
    for (double d : {0.004, 0.0005}) {
        auto sim = simulation_from(squeezed_sphere(d, 2e-3 * d, false));
        const double f = sim->wall_force(1).z; // the top platen is pushed up
        REQUIRE(f > 0.0);
        const double q = sim->particles_with_stress().octahedral_shear[0];
        CHECK(q ==
              Approx(std::sqrt(2.0) / 3.0 * 6.0 / std::numbers::pi * f / (d * d)).epsilon(0.01));
        CHECK(q == Approx(0.900 * f / (d * d)).epsilon(0.01));
        // Minor principal direction lies in the platens' plane, major along their axis.
        const PrincipalStresses ps = principal_stresses(sim->particles(), 0);
        CHECK(std::abs(ps.direction[0].z) == Approx(1.0).epsilon(1e-9));
        CHECK(std::abs(ps.direction[2].z) == Approx(0.0).margin(1e-9));
        CHECK(ps.value[0] == Approx(6.0 / std::numbers::pi * f / (d * d)).epsilon(0.01));
    }
}

TEST_CASE("The stress is summed when read, from the loads of the last step", "[stress]") {
    const double d = 0.004;
    auto sim = simulation_from(squeezed_sphere(d, 2e-3 * d, false));
    const double q0 = sim->particles_with_stress().octahedral_shear[0];
    // The top platen presses on: each read gives the q of the platen's
    // load at that step, while the steps between sum no stress.
    sim->set_wall_velocity(1, {0.0, 0.0, -1e-3});
    double q_before = q0;
    for (int round = 0; round < 3; ++round) {
        for (int s = 0; s < 200; ++s)
            sim->step();
        // Unread, the columns still hold the last read's values.
        CHECK(sim->particles().octahedral_shear[0] == q_before);
        const double f = sim->wall_force(1).z;
        const double q = sim->particles_with_stress().octahedral_shear[0];
        CHECK(q > q_before);
        CHECK(q == Approx(0.900 * f / (d * d)).epsilon(0.01));
        q_before = q;
    }
}

TEST_CASE("Equal loads on three axes give q close to zero", "[stress]") {
    auto sim = simulation_from(squeezed_sphere(0.004, 8e-6, true));
    const Particles& p = sim->particles_with_stress();
    const double mean = (p.stress.xx[0] + p.stress.yy[0] + p.stress.zz[0]) / 3.0;
    REQUIRE(mean > 0.0); // compression positive
    CHECK(p.octahedral_shear[0] < 1e-9 * mean);
}

TEST_CASE("q from invariants equals q from Eigen's principal stresses", "[stress]") {
    Particles p;
    p.stress.resize(1);
    const double c[6] = {3.0e6, -1.0e6, 2.5e6, 0.7e6, -1.2e6, 0.4e6};
    p.stress.xx[0] = c[0], p.stress.yy[0] = c[1], p.stress.zz[0] = c[2];
    p.stress.xy[0] = c[3], p.stress.xz[0] = c[4], p.stress.yz[0] = c[5];
    const PrincipalStresses ps = principal_stresses(p, 0);
    const auto& s = ps.value;
    CHECK(s[0] >= s[1]);
    CHECK(s[1] >= s[2]);
    const double q_principal =
        std::sqrt((s[0] - s[1]) * (s[0] - s[1]) + (s[1] - s[2]) * (s[1] - s[2]) +
                  (s[0] - s[2]) * (s[0] - s[2])) /
        3.0;
    CHECK(octahedral_shear_stress(c[0], c[1], c[2], c[3], c[4], c[5]) ==
          Approx(q_principal).epsilon(1e-12));
}
