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

#include <cmath>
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

// a * b + c rounded once where the build has fused multiply-adds, and
// twice where it has none, alike in a scalar and in every lane of a batch:
// xsimd 8 has no AVX-512 fma of its own (its generic one multiplies, then
// adds), and std::fma without the instructions is a slow library call.
inline double mul_add(double a, double b, double c) {
#if defined(__FMA__)
    return std::fma(a, b, c);
#else
    return a * b + c;
#endif
}
template <class A>
inline xsimd::batch<double, A> mul_add(const xsimd::batch<double, A>& a,
                                       const xsimd::batch<double, A>& b,
                                       const xsimd::batch<double, A>& c) {
#if defined(__AVX512F__)
    if constexpr (xsimd::batch<double, A>::size == 8)
        return _mm512_fmadd_pd(a, b, c);
#endif
#if defined(__FMA__)
    if constexpr (xsimd::batch<double, A>::size == 4)
        return _mm256_fmadd_pd(a, b, c);
    if constexpr (xsimd::batch<double, A>::size == 2)
        return _mm_fmadd_pd(a, b, c);
#endif
    return a * b + c;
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
    static double reduce_max(double v) { return v; }
    static std::size_t lane(Index i, std::size_t) { return i; }
    // Fields `line * 8` ... `line * 8 + 7` of particle i's record in a table
    // of records of `stride` doubles, into out[0] ... out[7].
    template <std::size_t stride>
    static void gather_line(const double* records, Index i, std::size_t line, double* out) {
        const double* r = records + i * stride + line * 8;
        for (std::size_t f = 0; f < 8; ++f)
            out[f] = r[f];
    }
    static void store_float_lines(const double (&in)[8], float* at) {
        for (std::size_t f = 0; f < 8; ++f)
            at[f] = static_cast<float>(in[f]);
    }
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
    // (xsimd 8 has no reduce_max.)
    static double reduce_max(const Batch& v) {
        alignas(A::alignment()) double lanes[width];
        v.store_aligned(lanes);
        double m = lanes[0];
        for (std::size_t l = 1; l < width; ++l)
            m = lanes[l] > m ? lanes[l] : m;
        return m;
    }
    static std::size_t lane(Index i, std::size_t l) {
        return i.at[l];
    }
    // Fields `line * 8` ... `line * 8 + 7` of each lane's record (one cache
    // line of a 64-byte aligned table), as eight batches: the lanes' lines
    // are loaded whole and transposed, one line fetch a lane where column
    // gathers fetch one line per column.
    template <std::size_t stride>
    static void gather_line(const double* records, Index i, std::size_t line, Batch* out) {
        const double* base = records + line * 8;
#if defined(__AVX512F__)
        if constexpr (width == 8) {
            __m512d lanes[8], fields[8];
            for (std::size_t l = 0; l < 8; ++l)
                lanes[l] = _mm512_load_pd(base + std::size_t(i.at[l]) * stride);
            transpose(lanes, fields);
            for (std::size_t f = 0; f < 8; ++f)
                out[f] = fields[f];
            return;
        }
#endif
        alignas(A::alignment()) double lanes[8][width];
        for (std::size_t l = 0; l < width; ++l) {
            const double* r = base + std::size_t(i.at[l]) * stride;
            for (std::size_t f = 0; f < 8; ++f)
                lanes[f][l] = r[f];
        }
        for (std::size_t f = 0; f < 8; ++f)
            out[f] = Batch::load_aligned(lanes[f]);
    }
    // The inverse, rounded to float: eight batches become the 8-float
    // (32-byte) records of the lanes' consecutive entries `at` ... `at +
    // width - 1`, 32-byte aligned. (The conversion intrinsic draws GCC 12's
    // false positive described at transpose.)
#if !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
    static void store_float_lines(const Batch (&in)[8], float* at) {
#if defined(__AVX512F__)
        if constexpr (width == 8) {
            __m256 fields[8], lanes[8];
            for (std::size_t f = 0; f < 8; ++f)
                fields[f] = _mm512_cvtpd_ps(in[f]);
            transpose(fields, lanes);
            for (std::size_t l = 0; l < 8; ++l)
                _mm256_store_ps(at + 8 * l, lanes[l]);
            return;
        }
#endif
        alignas(A::alignment()) double fields[8][width];
        for (std::size_t f = 0; f < 8; ++f)
            in[f].store_aligned(fields[f]);
        for (std::size_t l = 0; l < width; ++l)
            for (std::size_t f = 0; f < 8; ++f)
                at[8 * l + f] = static_cast<float>(fields[f][l]);
    }
#if !defined(__clang__)
#pragma GCC diagnostic pop
#endif

private:
#if defined(__AVX512F__)
    // An 8 x 8 transpose in 24 shuffles: out[f][l] = in[l][f]. (GCC 12
    // warns that the intrinsics' own undefined pass-through operand is
    // uninitialized once they are inlined: a false positive.)
#if !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
    static void transpose(const __m512d (&in)[8], __m512d (&out)[8]) {
        __m512d t[8];
        for (std::size_t l = 0; l < 8; l += 2) {
            t[l] = _mm512_unpacklo_pd(in[l], in[l + 1]);     // fields 0 2 4 6 of l, l+1
            t[l + 1] = _mm512_unpackhi_pd(in[l], in[l + 1]); // fields 1 3 5 7
        }
        const __m512i low = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
        const __m512i high = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
        __m512d u[8]; // u[4g + f]: fields f and f + 4 of lanes 4g ... 4g + 3
        for (std::size_t g = 0; g < 2; ++g) {
            const __m512d* q = t + 4 * g;
            u[4 * g + 0] = _mm512_permutex2var_pd(q[0], low, q[2]);
            u[4 * g + 1] = _mm512_permutex2var_pd(q[1], low, q[3]);
            u[4 * g + 2] = _mm512_permutex2var_pd(q[0], high, q[2]);
            u[4 * g + 3] = _mm512_permutex2var_pd(q[1], high, q[3]);
        }
        for (std::size_t f = 0; f < 4; ++f) {
            out[f] = _mm512_shuffle_f64x2(u[f], u[4 + f], 0x44);
            out[f + 4] = _mm512_shuffle_f64x2(u[f], u[4 + f], 0xEE);
        }
    }
    // The same for floats, 8 x 8 in 24 shuffles.
    static void transpose(const __m256 (&in)[8], __m256 (&out)[8]) {
        __m256 t[8], u[8];
        for (std::size_t l = 0; l < 8; l += 2) {
            t[l] = _mm256_unpacklo_ps(in[l], in[l + 1]);
            t[l + 1] = _mm256_unpackhi_ps(in[l], in[l + 1]);
        }
        for (std::size_t g = 0; g < 8; g += 4) {
            u[g + 0] = _mm256_shuffle_ps(t[g], t[g + 2], _MM_SHUFFLE(1, 0, 1, 0));
            u[g + 1] = _mm256_shuffle_ps(t[g], t[g + 2], _MM_SHUFFLE(3, 2, 3, 2));
            u[g + 2] = _mm256_shuffle_ps(t[g + 1], t[g + 3], _MM_SHUFFLE(1, 0, 1, 0));
            u[g + 3] = _mm256_shuffle_ps(t[g + 1], t[g + 3], _MM_SHUFFLE(3, 2, 3, 2));
        }
        for (std::size_t f = 0; f < 4; ++f) {
            out[f] = _mm256_permute2f128_ps(u[f], u[4 + f], 0x20);
            out[f + 4] = _mm256_permute2f128_ps(u[f], u[4 + f], 0x31);
        }
    }
#if !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#endif
};

} // namespace crumble
