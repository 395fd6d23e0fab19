#pragma once
// A plain 3-vector for per-contact arithmetic. Particle data itself lives in
// structure-of-arrays columns (engine/core/particles.hpp); a Vec3 is only the
// temporary a kernel assembles from those columns. The lane type T is a
// scalar (double, float) or an xsimd batch, so that one contact law serves
// the scalar reference loop and the SIMD kernels (kernels/lanes.hpp).

#include <cmath>
#include <type_traits>

namespace crumble {

template <class T> struct Vec3T {
    T x = T(0), y = T(0), z = T(0);

    constexpr Vec3T& operator+=(Vec3T o) {
        x += o.x, y += o.y, z += o.z;
        return *this;
    }
    constexpr Vec3T& operator-=(Vec3T o) {
        x -= o.x, y -= o.y, z -= o.z;
        return *this;
    }
    constexpr Vec3T& operator*=(std::type_identity_t<T> s) {
        x *= s, y *= s, z *= s;
        return *this;
    }
};

using Vec3 = Vec3T<double>;

template <class T> constexpr Vec3T<T> operator+(Vec3T<T> a, Vec3T<T> b) {
    return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T> constexpr Vec3T<T> operator-(Vec3T<T> a, Vec3T<T> b) {
    return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T> constexpr Vec3T<T> operator-(Vec3T<T> a) {
    return {-a.x, -a.y, -a.z};
}
// The scalar side is not deduced, so that a literal scales a vector of batches.
template <class T> constexpr Vec3T<T> operator*(std::type_identity_t<T> s, Vec3T<T> a) {
    return {s * a.x, s * a.y, s * a.z};
}
template <class T> constexpr Vec3T<T> operator*(Vec3T<T> a, std::type_identity_t<T> s) {
    return s * a;
}
template <class T> constexpr T dot(Vec3T<T> a, Vec3T<T> b) {
    return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T> constexpr Vec3T<T> cross(Vec3T<T> a, Vec3T<T> b) {
    return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class T> inline T norm(Vec3T<T> a) {
    using std::sqrt;
    return sqrt(dot(a, a));
}

} // namespace crumble
