#include "io/render.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace crumble {

namespace {

// Original grains in sand, fragments warmer and darker with each generation.
Vec3 colour_of(std::uint32_t generation) {
    static const Vec3 palette[] = {{0.80, 0.74, 0.62},
                                   {0.96, 0.55, 0.10},
                                   {0.86, 0.16, 0.12},
                                   {0.58, 0.12, 0.62},
                                   {0.15, 0.30, 0.85}};
    return palette[std::min<std::uint32_t>(generation, std::size(palette) - 1)];
}

Vec3 normalized(Vec3 v) {
    return (1.0 / norm(v)) * v;
}

} // namespace

Image render(const Frame& f, const Camera& cam) {
    Image img{cam.width, cam.height, {}};
    img.rgb.resize(static_cast<std::size_t>(cam.width) * cam.height * 3);
    for (std::size_t p = 0; p < img.rgb.size(); ++p)
        img.rgb[p] = background[p % 3];
    if (f.size() == 0)
        return img;

    // View frame: `toward` points from the scene to the camera.
    const double az = cam.azimuth * std::numbers::pi / 180,
                 el = cam.elevation * std::numbers::pi / 180;
    const Vec3 toward{std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
    const Vec3 right =
        std::abs(toward.z) > 0.999 ? Vec3{1, 0, 0} : normalized(cross(Vec3{0, 0, 1}, toward));
    const Vec3 up = cross(toward, right);

    Vec3 lo{1e300, 1e300, 1e300}, hi = -lo;
    for (std::size_t i = 0; i < f.size(); ++i) {
        const Vec3 p = f.position.get(i);
        const double r = f.radius[i];
        lo = {std::min(lo.x, p.x - r), std::min(lo.y, p.y - r), std::min(lo.z, p.z - r)};
        hi = {std::max(hi.x, p.x + r), std::max(hi.y, p.y + r), std::max(hi.z, p.z + r)};
    }
    const Vec3 centre = 0.5 * (lo + hi);
    const double extent = std::max(0.5 * norm(hi - lo), 1e-300);
    const double scale =
        cam.zoom * 0.5 * std::min(cam.width, cam.height) / (1.02 * extent); // pixels a metre

    const Vec3 light = normalized({-0.45, 0.55, 0.70}); // upper left, in front (view coordinates)
    std::vector<float> depth(static_cast<std::size_t>(cam.width) * cam.height,
                             -std::numeric_limits<float>::infinity());
    for (std::size_t i = 0; i < f.size(); ++i) {
        const Vec3 d = f.position.get(i) - centre;
        const double z = dot(d, toward);
        if (cam.cut && z > 0)
            continue;
        const double cx = 0.5 * cam.width + dot(d, right) * scale;
        const double cy = 0.5 * cam.height - dot(d, up) * scale;
        const double rp = f.radius[i] * scale;
        const int x0 = std::max(0, static_cast<int>(std::floor(cx - rp)));
        const int x1 = std::min(cam.width - 1, static_cast<int>(std::ceil(cx + rp)));
        const int y0 = std::max(0, static_cast<int>(std::floor(cy - rp)));
        const int y1 = std::min(cam.height - 1, static_cast<int>(std::ceil(cy + rp)));
        const Vec3 colour = colour_of(f.generation_of(i));
        for (int y = y0; y <= y1; ++y) {
            const double dy = y + 0.5 - cy;
            for (int x = x0; x <= x1; ++x) {
                const double dx = x + 0.5 - cx, h2 = rp * rp - dx * dx - dy * dy;
                if (h2 < 0)
                    continue;
                const double h = std::sqrt(h2);
                const std::size_t px = static_cast<std::size_t>(y) * cam.width + x;
                const float surface = static_cast<float>(z * scale + h);
                if (surface <= depth[px])
                    continue;
                depth[px] = surface;
                const Vec3 n{dx / rp, -dy / rp, h / rp};
                const double shade = 0.28 + 0.72 * std::max(0.0, dot(n, light));
                const double shine =
                    std::pow(std::max(0.0, dot(normalized(light + Vec3{0, 0, 1}), n)), 40);
                const Vec3 c = shade * colour + Vec3{0.25, 0.25, 0.25} * shine;
                for (int k = 0; k < 3; ++k)
                    img.rgb[3 * px + k] =
                        static_cast<std::uint8_t>(std::clamp(255.0 * (k == 0   ? c.x
                                                                      : k == 1 ? c.y
                                                                               : c.z),
                                                             0.0, 255.0));
            }
        }
    }
    return img;
}

void write_png(std::ostream& out, const Image& img) {
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!info) {
        png_destroy_write_struct(&png, nullptr);
        throw std::runtime_error("libpng: cannot start a PNG");
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        throw std::runtime_error("libpng: writing the PNG failed");
    }
    png_set_write_fn(
        png, &out,
        [](png_structp p, png_bytep data, png_size_t size) {
            static_cast<std::ostream*>(png_get_io_ptr(p))
                ->write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
        },
        [](png_structp p) { static_cast<std::ostream*>(png_get_io_ptr(p))->flush(); });
    png_set_IHDR(png, info, img.width, img.height, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int y = 0; y < img.height; ++y)
        png_write_row(png, img.rgb.data() + static_cast<std::size_t>(y) * img.width * 3);
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
}

} // namespace crumble
