// The particles' stress sum, apart from engine/core/stress.cpp because it is
// compiled without contraction (engine/CMakeLists.txt), so that its
// registers and its scalar reference round alike, while the eigen solve
// there, whose bits set the split directions, keeps the compiler's default.

#include "engine/core/stress.hpp"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace crumble {

namespace {

// A particle's pair loads one at a time (the scalar reference).
struct PairStressSum {
    double ri;
    StressSum sigma{};

    void add(const PairContacts& pc, std::size_t k) {
        sigma.add(ri - 0.5 * pc.overlap(k), pc.normal(k), pc.force(k));
    }
    StressSum sum() const { return sigma; }
};

#if defined(__AVX2__)
// The same sum four doubles a register: the diagonal (xx yy zz) in one, the
// off-diagonal (xy xz yz) in the other, from a load line's two halves
// (force and overlap; normal and elastic overlap) as the force sum loads
// them. StressSum's operations in its order, lane by lane, so the same bits.
struct PairStressQuadSum {
    __m256d r;
    __m256d diagonal = _mm256_setzero_pd(), off_diagonal = diagonal;

    explicit PairStressQuadSum(double ri) : r(_mm256_set1_pd(ri)) {}
    void add(const PairContacts& pc, std::size_t k) {
        const float* line = pc.load(k);
        const __m256d f = _mm256_cvtps_pd(_mm_load_ps(line));     // fx fy fz overlap
        const __m256d n = _mm256_cvtps_pd(_mm_load_ps(line + 4)); // nx ny nz elastic
        const __m256d half = _mm256_set1_pd(0.5);
        const __m256d arm = _mm256_sub_pd(r, _mm256_mul_pd(half, _mm256_permute4x64_pd(f, 0xFF)));
        diagonal = _mm256_add_pd(diagonal, _mm256_mul_pd(_mm256_mul_pd(arm, n), f));
        // n.x f.y + n.y f.x, n.x f.z + n.z f.x, n.y f.z + n.z f.y
        const auto xxy = [](__m256d v) { return _mm256_permute4x64_pd(v, 0x50); };
        const auto yzz = [](__m256d v) { return _mm256_permute4x64_pd(v, 0xA9); };
        const __m256d mixed =
            _mm256_add_pd(_mm256_mul_pd(xxy(n), yzz(f)), _mm256_mul_pd(yzz(n), xxy(f)));
        off_diagonal = _mm256_add_pd(off_diagonal, _mm256_mul_pd(_mm256_mul_pd(half, arm), mixed));
    }
    StressSum sum() const {
        alignas(32) double d[4], o[4];
        _mm256_store_pd(d, diagonal), _mm256_store_pd(o, off_diagonal);
        return {d[0], d[1], d[2], o[0], o[1], o[2]};
    }
};
#endif

template <class PairSum>
void sum_stress(Particles& p, const PairList& pairs, const PairContacts& pc,
                const WallPairList& wall_pairs, const ContactColumns& wc, BoundaryContacts membrane,
                std::size_t first, std::size_t last) {
    for (std::size_t i = first; i != last; ++i) {
        const double ri = p.radius[i];
        PairSum pair_sum{ri};
        for (std::uint32_t k = pairs.offset[i]; k < pairs.offset[i + 1]; ++k)
            pair_sum.add(pc, k);
        for (std::uint32_t q = pairs.reverse_offset[i]; q < pairs.reverse_offset[i + 1]; ++q)
            pair_sum.add(pc, pairs.reverse_pair[q]);
        StressSum sigma = pair_sum.sum();
        for (std::uint32_t k = wall_pairs.offset[i]; k < wall_pairs.offset[i + 1]; ++k)
            sigma.add(ri - 0.5 * wc.overlap[k], wc.normal.get(k), wc.force.get(k));
        if (membrane.pairs) {
            const ContactColumns& mc = *membrane.contacts;
            for (std::uint32_t k = membrane.pairs->offset[i]; k < membrane.pairs->offset[i + 1];
                 ++k)
                sigma.add(ri - 0.5 * mc.overlap[k], mc.normal.get(k), mc.force.get(k));
        }
        sigma.store(p, i);
    }
}

} // namespace

void sum_particle_stress(Particles& p, const PairList& pairs, const PairContacts& pair_contacts,
                         const WallPairList& wall_pairs, const ContactColumns& wall_contacts,
                         BoundaryContacts membrane, std::size_t first, std::size_t last,
                         ForceKernel kernel) {
#if defined(__AVX2__)
    if (kernel == ForceKernel::simd)
        return sum_stress<PairStressQuadSum>(p, pairs, pair_contacts, wall_pairs, wall_contacts,
                                             membrane, first, last);
#endif
    sum_stress<PairStressSum>(p, pairs, pair_contacts, wall_pairs, wall_contacts, membrane, first,
                              last);
}

void sum_particle_stress(const ParticleBlocks& blocks, Particles& p, const PairList& pairs,
                         const PairContacts& pair_contacts, const WallPairList& wall_pairs,
                         const ContactColumns& wall_contacts, BoundaryContacts membrane,
                         ForceKernel kernel) {
    blocks.for_each(p.size(), [&](std::size_t first, std::size_t last) {
        sum_particle_stress(p, pairs, pair_contacts, wall_pairs, wall_contacts, membrane, first,
                            last, kernel);
    });
}

} // namespace crumble
