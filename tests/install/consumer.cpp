// One grain falling freely for 1,000 steps of 1 us: velocity Verlet gives
// v_z = -g t exactly, so the printed speed checks that the installed
// headers and libraries work together, not only that they link.
#include "engine/simulation/simulation.hpp"
#include "io/scene.hpp"

#include <cstdio>

int main() {
    const crumble::Scene scene = crumble::parse_scene(R"([run]
dt = 1e-6
steps = 1000
gravity = [0.0, 0.0, -9.81]
[material.sand]
shear_modulus = 28e9
poisson = 0.25
density = 2650.0
[[particle]]
material = "sand"
radius = 0.002
position = [0.0, 0.0, 0.0]
)",
                                                      "consumer.toml", ".");
    crumble::Simulation sim(scene.world);
    for (int s = 0; s < 1000; ++s)
        sim.step();
    std::printf("particles %zu time %.9g vz %.9g\n", sim.particles().size(), sim.time(),
                sim.particles().velocity.z[0]);
    return 0;
}
