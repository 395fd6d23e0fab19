// Conservation: an undamped, frictionless gas of spheres in a closed box.

#include "helpers.hpp"

#include <catch2/catch.hpp>

using namespace crumble;
using namespace crumble::test;

TEST_CASE("Undamped frictionless collisions in a box conserve energy over 1e5 steps", "[energy]") {
    std::string scene = "[run]\nduration = 1.0\nseed = 7\n" + material("sand") +
                        "[[random_packing]]\nmaterial = \"sand\"\ncount = 40\nradius_min = 0.0015\n"
                        "radius_max = 0.0025\nregion = \"box\"\nbox_min = [0.0, 0.0, 0.0]\n"
                        "box_max = [0.02, 0.02, 0.02]\ngap = 1e-5\nrandom_speed = 0.5\n";
    const char* names[6] = {"x0", "x1", "y0", "y1", "z0", "z1"};
    const char* points[6] = {"[0,0,0]",    "[0.02,0,0]", "[0,0,0]",
                             "[0,0.02,0]", "[0,0,0]",    "[0,0,0.02]"};
    const char* normals[6] = {"[1,0,0]", "[-1,0,0]", "[0,1,0]", "[0,-1,0]", "[0,0,1]", "[0,0,-1]"};
    for (int k = 0; k < 6; ++k)
        scene += std::string("[[wall]]\nname = \"") + names[k] +
                 "\"\nkind = \"plane\"\nmaterial = \"sand\"\n"
                 "point = " +
                 points[k] + "\nnormal = " + normals[k] + "\n";
    auto sim = simulation_from(scene);
    REQUIRE_FALSE(sim->particles().has_spin()); // frictionless: no spin column

    // Between contacts the total energy is all kinetic, so the error read
    // there is what the integrator has accumulated, not the O(dt^2)
    // excursion of the elastic energy inside a contact.
    const double e0 = sim->energies().total();
    double worst = 0.0;
    std::size_t free_samples = 0, contact_samples = 0;
    for (int s = 0; s < 100000 || sim->touching_contacts() > 0; ++s) {
        sim->step();
        if (sim->touching_contacts() > 0) {
            ++contact_samples;
            continue;
        }
        ++free_samples;
        worst = std::max(worst, std::abs(sim->energies().total() - e0) / e0);
    }
    const double drift = std::abs(sim->energies().total() - e0) / e0;
    INFO("relative drift " << drift << ", worst " << worst << ", steps in contact "
                           << contact_samples << ", free " << free_samples);
    CHECK(contact_samples > 5000); // the gas did collide, often
    CHECK(drift < 1e-4);
    CHECK(worst < 1e-4);
}
