#include "engine/stress.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <numbers>

namespace crumble {

double octahedral_shear_stress(double xx, double yy, double zz, double xy, double xz, double yz) {
    const double j2 =
        ((xx - yy) * (xx - yy) + (yy - zz) * (yy - zz) + (zz - xx) * (zz - xx)) / 6.0 + xy * xy +
        xz * xz + yz * yz;
    return std::sqrt(2.0 * j2 / 3.0);
}

void accumulate_stress(const ParticleBlocks& blocks, Particles& p, const PairList& pairs,
                       const ContactColumns& pc, const WallPairList& wall_pairs,
                       const ContactColumns& wc, BoundaryContacts membrane) {
    blocks.for_each(p.size(), [&](std::size_t first, std::size_t last) {
        for (std::size_t i = first; i != last; ++i) {
            const double ri = p.radius[i];
            double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
            // Every contact adds (R - overlap/2) sym(n (x) f): the branch vector
            // is -(R - overlap/2) n for the first particle with force f, and
            // +(R - overlap/2) n for the partner with force -f; the minus of
            // compression-positive cancels either sign.
            const auto add = [&](const ContactColumns& c, std::uint32_t k) {
                const double arm = ri - 0.5 * c.overlap[k];
                const Vec3 n = c.normal.get(k), f = c.force.get(k);
                xx += arm * n.x * f.x;
                yy += arm * n.y * f.y;
                zz += arm * n.z * f.z;
                xy += 0.5 * arm * (n.x * f.y + n.y * f.x);
                xz += 0.5 * arm * (n.x * f.z + n.z * f.x);
                yz += 0.5 * arm * (n.y * f.z + n.z * f.y);
            };
            for (std::uint32_t k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k)
                add(pc, k);
            for (std::uint32_t r2 = pairs.reverse_offset[i]; r2 < pairs.reverse_offset[i + 1]; ++r2)
                add(pc, pairs.reverse_pair[r2]);
            for (std::uint32_t k = wall_pairs.offset[i]; k < wall_pairs.offset[i + 1]; ++k)
                add(wc, k);
            if (membrane.pairs)
                for (std::uint32_t k = membrane.pairs->offset[i]; k < membrane.pairs->offset[i + 1];
                     ++k)
                    add(*membrane.contacts, k);
            const double inv_volume = 3.0 / (4.0 * std::numbers::pi * ri * ri * ri);
            xx *= inv_volume, yy *= inv_volume, zz *= inv_volume;
            xy *= inv_volume, xz *= inv_volume, yz *= inv_volume;
            p.stress.xx[i] = xx, p.stress.yy[i] = yy, p.stress.zz[i] = zz;
            p.stress.xy[i] = xy, p.stress.xz[i] = xz, p.stress.yz[i] = yz;
            p.octahedral_shear[i] = octahedral_shear_stress(xx, yy, zz, xy, xz, yz);
        }
    });
}

PrincipalStresses principal_stresses(const Particles& p, std::size_t i) {
    Eigen::Matrix3d s;
    s << p.stress.xx[i], p.stress.xy[i], p.stress.xz[i], //
        p.stress.xy[i], p.stress.yy[i], p.stress.yz[i],  //
        p.stress.xz[i], p.stress.yz[i], p.stress.zz[i];
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(s);
    // Eigen sorts ascending; principal stresses are named from the largest.
    PrincipalStresses out;
    for (int k = 0; k < 3; ++k) {
        out.value[k] = solver.eigenvalues()[2 - k];
        const auto v = solver.eigenvectors().col(2 - k);
        out.direction[k] = {v[0], v[1], v[2]};
    }
    return out;
}

} // namespace crumble
