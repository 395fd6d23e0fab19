#pragma once
// The point of a triangle nearest to a point, the membrane's contact
// geometry. Inline: the membrane calls it for every candidate triangle of
// every grain, each step, and a call returns its result through memory.

#include "kernels/vec3.hpp"

#include <array>
#include <cstdint>

namespace crumble {

// Where a point lies nearest on a triangle: the point, its barycentric
// weights on (a, b, c), and the feature it lies on.
enum class TriangleFeature : std::uint8_t {
    face,
    vertex_a,
    vertex_b,
    vertex_c,
    edge_ab,
    edge_bc,
    edge_ca
};
struct TrianglePoint {
    Vec3 point;
    std::array<double, 3> weight;
    TriangleFeature feature;
};

// Ericson, Real-Time Collision Detection §5.1.5: the Voronoi regions of the
// vertices, then of the edges, else the face.
inline TrianglePoint closest_point_on_triangle(Vec3 p, Vec3 a, Vec3 b, Vec3 c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0.0 && d2 <= 0.0)
        return {a, {1, 0, 0}, TriangleFeature::vertex_a};
    const Vec3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0.0 && d4 <= d3)
        return {b, {0, 1, 0}, TriangleFeature::vertex_b};
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        const double t = d1 / (d1 - d3);
        return {a + t * ab, {1 - t, t, 0}, TriangleFeature::edge_ab};
    }
    const Vec3 cp = p - c;
    const double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0.0 && d5 <= d6)
        return {c, {0, 0, 1}, TriangleFeature::vertex_c};
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
        const double t = d2 / (d2 - d6);
        return {a + t * ac, {1 - t, 0, t}, TriangleFeature::edge_ca};
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) {
        const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return {b + t * (c - b), {0, 1 - t, t}, TriangleFeature::edge_bc};
    }
    const double denom = 1.0 / (va + vb + vc);
    const double v = vb * denom, w = vc * denom;
    return {a + v * ab + w * ac, {1 - v - w, v, w}, TriangleFeature::face};
}

} // namespace crumble
