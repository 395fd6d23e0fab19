#include "engine/core/stress.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>

namespace crumble {

double octahedral_shear_stress(double xx, double yy, double zz, double xy, double xz, double yz) {
    const double j2 =
        ((xx - yy) * (xx - yy) + (yy - zz) * (yy - zz) + (zz - xx) * (zz - xx)) / 6.0 + xy * xy +
        xz * xz + yz * yz;
    return std::sqrt(2.0 * j2 / 3.0);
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
