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
    using Index = xsimd::batch<std::int64_t, A>;
    static constexpr std::size_t width = Batch::size;
    // Lists hold 32-bit indices; the gathers of doubles take 64-bit ones.
    static Index index(const std::uint32_t* at) {
        alignas(A::alignment()) std::int64_t wide[width];
        for (std::size_t l = 0; l < width; ++l)
            wide[l] = at[l];
        return Index::load_aligned(wide);
    }
    static Batch gather(const double* column, const Index& i) { return Batch::gather(column, i); }
    static Batch load(const double* at) { return Batch::load_unaligned(at); }
    static void store(double* at, const Batch& v) { v.store_unaligned(at); }
    static bool any(const typename Batch::batch_bool_type& b) { return xsimd::any(b); }
    static std::size_t lane(const Index& i, std::size_t l) {
        return static_cast<std::size_t>(i.get(l));
    }
};

} // namespace crumble
