#pragma once
// Lane types for kernels written once. A kernel is a template on its lane
// type T: a scalar (double) for the reference loop, one contact per call, or
// an xsimd batch for the SIMD loop, Lanes<T>::width contacts per call. What
// it needs beyond arithmetic is here: a branch-free choice (the conditional
// operator for a scalar, xsimd::select for a batch, found by argument-
// dependent lookup), and gathers, loads and stores of columns. Both sides of
// a choice are always evaluated, so a kernel keeps the side it discards free
// of traps (it may hold inf or NaN; no floating-point trap is enabled).

#include "kernels/vec3.hpp"

#include <xsimd/xsimd.hpp>

#include <cstddef>
#include <cstdint>

namespace crumble {

// The batch of doubles of the instruction set this build was compiled for
// (xsimd's default architecture, reported by `crumble --version`).
using SimdDouble = xsimd::batch<double>;

inline double select(bool c, double a, double b) {
    return c ? a : b;
}
template <class Mask, class T> inline Vec3T<T> select(const Mask& c, Vec3T<T> a, Vec3T<T> b) {
    return {select(c, a.x, b.x), select(c, a.y, b.y), select(c, a.z, b.z)};
}

template <class T> struct Lanes;

template <> struct Lanes<double> {
    using Index = std::size_t;
    static constexpr std::size_t width = 1;
    static Index index(const std::uint32_t* at) { return *at; }
    static double gather(const double* column, Index i) { return column[i]; }
    static double load(const double* at) { return *at; }
    static void store(double* at, double v) { *at = v; }
    static bool any(bool b) { return b; }
    static std::size_t lane(Index i, std::size_t) { return i; }
};

template <class A> struct Lanes<xsimd::batch<double, A>> {
    using Batch = xsimd::batch<double, A>;
    static constexpr std::size_t width = Batch::size;
    // The lanes' particle indices, as the list holds them.
    struct Index {
        const std::uint32_t* at;
    };
    static Index index(const std::uint32_t* at) { return {at}; }
    // The hardware gather by 32-bit index where there is one (measured on
    // dense-30: 1.4x the step rate of lane-by-lane loads). xsimd 8's own
    // gather of doubles takes 64-bit indices and, for AVX-512, is an
    // out-of-line element-wise call (it was 42 % of the step).
    static Batch gather(const double* column, Index i) {
#if defined(__AVX512F__)
        if constexpr (width == 8)
            return _mm512_mask_i32gather_pd(
                _mm512_setzero_pd(), 0xff,
                _mm256_loadu_si256(reinterpret_cast<const __m256i*>(i.at)), column, 8);
#endif
#if defined(__AVX2__)
        if constexpr (width == 4)
            return _mm256_mask_i32gather_pd(_mm256_setzero_pd(), column,
                                            _mm_loadu_si128(reinterpret_cast<const __m128i*>(i.at)),
                                            _mm256_castsi256_pd(_mm256_set1_epi64x(-1)), 8);
#endif
        alignas(A::alignment()) double lanes[width];
        for (std::size_t l = 0; l < width; ++l)
            lanes[l] = column[i.at[l]];
        return Batch::load_aligned(lanes);
    }
    static Batch load(const double* at) {
        return Batch::load_unaligned(at);
    }
    static void store(double* at, const Batch& v) {
        v.store_unaligned(at);
    }
    static bool any(const typename Batch::batch_bool_type& b) {
        return xsimd::any(b);
    }
    static std::size_t lane(Index i, std::size_t l) {
        return i.at[l];
    }
};

} // namespace crumble
