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

void accumulate_stress(Particles& p, const PairList& pairs, const PairPacking& pair_loads,
                       const WallPairList& wall_pairs, const ContactColumns& wc,
                       BoundaryContacts membrane, std::size_t first, std::size_t last) {
    using R = PairPacking;
    const double* loads = pair_loads.loads.data();
    {
        for (std::size_t i = first; i != last; ++i) {
            const double ri = p.radius[i];
            double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
            // Every contact adds (R - overlap/2) sym(n (x) f): the branch vector
            // is -(R - overlap/2) n for the first particle with force f, and
            // +(R - overlap/2) n for the partner with force -f; the minus of
            // compression-positive cancels either sign.
            const auto add_arm = [&](double arm, Vec3 n, Vec3 f) {
                xx += arm * n.x * f.x;
                yy += arm * n.y * f.y;
                zz += arm * n.z * f.z;
                xy += 0.5 * arm * (n.x * f.y + n.y * f.x);
                xz += 0.5 * arm * (n.x * f.z + n.z * f.x);
                yz += 0.5 * arm * (n.y * f.z + n.z * f.y);
            };
            const auto add = [&](const ContactColumns& c, std::uint32_t k) {
                add_arm(ri - 0.5 * c.overlap[k], c.normal.get(k), c.force.get(k));
            };
            const auto add_pair = [&](std::uint32_t k, std::size_t arm) {
                const double* l = loads + std::size_t(k) * R::load_stride;
                add_arm(l[arm], {l[R::nx], l[R::ny], l[R::nz]}, {l[R::fx], l[R::fy], l[R::fz]});
            };
            for (std::uint32_t k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k)
                add_pair(k, R::arm_first);
            for (std::uint32_t r2 = pairs.reverse_offset[i]; r2 < pairs.reverse_offset[i + 1]; ++r2)
                add_pair(pairs.reverse_pair[r2], R::arm_partner);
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
    }
}

void accumulate_stress(const ParticleBlocks& blocks, Particles& p, const PairList& pairs,
                       const PairPacking& pair_loads, const WallPairList& wall_pairs,
                       const ContactColumns& wall_contacts, BoundaryContacts membrane) {
    blocks.for_each(p.size(), [&](std::size_t first, std::size_t last) {
        accumulate_stress(p, pairs, pair_loads, wall_pairs, wall_contacts, membrane, first, last);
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
