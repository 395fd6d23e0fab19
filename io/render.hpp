#pragma once
// A frame drawn as shaded spheres: an orthographic z-buffer splatter on the
// CPU (exact sphere silhouettes and depths, one Lambert light), fragments
// coloured by generation, optionally cut in half to show the inside (the
// paper's Fig. 4a). Hundreds of thousands of spheres take well under a second.

#include "io/trajectory.hpp"

#include <cstdint>
#include <ostream>
#include <vector>

namespace crumble {

struct Camera {
    int width = 800, height = 800;
    double azimuth = 30.0, elevation = 20.0; // degrees
    double zoom = 1.0;
    bool cut = false; // drop the spheres whose centres lie in the half nearer the camera
};

struct Image {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb; // row-major from the top, 3 bytes a pixel
};

inline constexpr std::uint8_t background[3] = {255, 255, 255};

Image render(const Frame& frame, const Camera& camera);

// PNG, 8-bit RGB (libpng).
void write_png(std::ostream& out, const Image& image);

} // namespace crumble
