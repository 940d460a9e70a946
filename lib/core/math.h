// Small vector, box and ray math shared by host and device code. Float is the rendering
// precision; Vec3d exists for import and preprocessing where coordinates must stay exact.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"

namespace hv {

template <typename T>
struct Vec3T {
  T x = 0, y = 0, z = 0;

  constexpr Vec3T() = default;
  HV_HOST_DEVICE constexpr Vec3T(T x_, T y_, T z_) : x(x_), y(y_), z(z_) {}
  template <typename U>
  HV_HOST_DEVICE constexpr explicit Vec3T(const Vec3T<U>& o) : x(T(o.x)), y(T(o.y)), z(T(o.z)) {}

  HV_HOST_DEVICE constexpr T operator[](int axis) const {
    return axis == 0 ? x : (axis == 1 ? y : z);
  }
  HV_HOST_DEVICE constexpr T& operator[](int axis) { return axis == 0 ? x : (axis == 1 ? y : z); }
  HV_HOST_DEVICE constexpr Vec3T operator+(const Vec3T& o) const {
    return {x + o.x, y + o.y, z + o.z};
  }
  HV_HOST_DEVICE constexpr Vec3T operator-(const Vec3T& o) const {
    return {x - o.x, y - o.y, z - o.z};
  }
  HV_HOST_DEVICE constexpr Vec3T operator-() const { return {-x, -y, -z}; }
  HV_HOST_DEVICE constexpr Vec3T operator*(T s) const { return {x * s, y * s, z * s}; }
  HV_HOST_DEVICE constexpr Vec3T operator/(T s) const { return {x / s, y / s, z / s}; }
  HV_HOST_DEVICE constexpr Vec3T operator*(const Vec3T& o) const {
    return {x * o.x, y * o.y, z * o.z};
  }
  HV_HOST_DEVICE constexpr Vec3T operator/(const Vec3T& o) const {
    return {x / o.x, y / o.y, z / o.z};
  }
  HV_HOST_DEVICE constexpr Vec3T& operator+=(const Vec3T& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  HV_HOST_DEVICE constexpr Vec3T& operator-=(const Vec3T& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
  HV_HOST_DEVICE constexpr Vec3T& operator*=(T s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
  HV_HOST_DEVICE constexpr bool operator==(const Vec3T& o) const {
    return x == o.x && y == o.y && z == o.z;
  }
  HV_HOST_DEVICE constexpr bool operator!=(const Vec3T& o) const { return !(*this == o); }
};

using Vec3f = Vec3T<float>;
using Vec3d = Vec3T<double>;
using Vec3i = Vec3T<int32_t>;

template <typename T>
HV_HOST_DEVICE constexpr Vec3T<T> operator*(T s, const Vec3T<T>& v) {
  return v * s;
}
template <typename T>
HV_HOST_DEVICE constexpr T dot(const Vec3T<T>& a, const Vec3T<T>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <typename T>
HV_HOST_DEVICE constexpr Vec3T<T> cross(const Vec3T<T>& a, const Vec3T<T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <typename T>
HV_HOST_DEVICE inline T length(const Vec3T<T>& v) {
  return std::sqrt(dot(v, v));
}
template <typename T>
HV_HOST_DEVICE inline Vec3T<T> normalize(const Vec3T<T>& v) {
  T len = length(v);
  return len > T(0) ? v / len : Vec3T<T>{};
}
template <typename T>
HV_HOST_DEVICE constexpr T min_of(T a, T b) {
  return a < b ? a : b;
}
template <typename T>
HV_HOST_DEVICE constexpr T max_of(T a, T b) {
  return a > b ? a : b;
}
template <typename T>
HV_HOST_DEVICE constexpr T clamp_to(T v, T lo, T hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}
template <typename T>
HV_HOST_DEVICE constexpr Vec3T<T> vmin(const Vec3T<T>& a, const Vec3T<T>& b) {
  return {min_of(a.x, b.x), min_of(a.y, b.y), min_of(a.z, b.z)};
}
template <typename T>
HV_HOST_DEVICE constexpr Vec3T<T> vmax(const Vec3T<T>& a, const Vec3T<T>& b) {
  return {max_of(a.x, b.x), max_of(a.y, b.y), max_of(a.z, b.z)};
}
template <typename T>
HV_HOST_DEVICE inline bool is_finite(const Vec3T<T>& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// RGBA colour (or any 4-vector); premultiplied or straight is said where it is used.
struct Vec4f {
  float x = 0, y = 0, z = 0, w = 0;
  constexpr Vec4f() = default;
  HV_HOST_DEVICE constexpr Vec4f(float x_, float y_, float z_, float w_)
      : x(x_), y(y_), z(z_), w(w_) {}
  HV_HOST_DEVICE constexpr Vec4f operator+(const Vec4f& o) const {
    return {x + o.x, y + o.y, z + o.z, w + o.w};
  }
  HV_HOST_DEVICE constexpr Vec4f operator-(const Vec4f& o) const {
    return {x - o.x, y - o.y, z - o.z, w - o.w};
  }
  HV_HOST_DEVICE constexpr Vec4f operator*(float s) const { return {x * s, y * s, z * s, w * s}; }
  HV_HOST_DEVICE constexpr bool operator==(const Vec4f& o) const {
    return x == o.x && y == o.y && z == o.z && w == o.w;
  }
};

// Axis-aligned box; an empty box has lo > hi on some axis.
template <typename T>
struct Box3T {
  Vec3T<T> lo{T(1e30), T(1e30), T(1e30)};
  Vec3T<T> hi{T(-1e30), T(-1e30), T(-1e30)};

  HV_HOST_DEVICE constexpr bool empty() const { return lo.x > hi.x || lo.y > hi.y || lo.z > hi.z; }
  HV_HOST_DEVICE constexpr void extend(const Vec3T<T>& p) {
    lo = vmin(lo, p);
    hi = vmax(hi, p);
  }
  HV_HOST_DEVICE constexpr void extend(const Box3T& b) {
    lo = vmin(lo, b.lo);
    hi = vmax(hi, b.hi);
  }
  HV_HOST_DEVICE constexpr Vec3T<T> size() const { return hi - lo; }
  HV_HOST_DEVICE constexpr Vec3T<T> center() const { return (lo + hi) * T(0.5); }
  HV_HOST_DEVICE constexpr bool contains(const Vec3T<T>& p) const {
    return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
  }
  HV_HOST_DEVICE constexpr bool overlaps(const Box3T& b) const {
    return lo.x <= b.hi.x && b.lo.x <= hi.x && lo.y <= b.hi.y && b.lo.y <= hi.y && lo.z <= b.hi.z &&
           b.lo.z <= hi.z;
  }
};
using Box3f = Box3T<float>;
using Box3d = Box3T<double>;

struct Ray {
  Vec3f origin;
  Vec3f dir;  // unit length
};

// Slab test: clips [t_near, t_far] to the box; returns false when the ray misses it.
HV_HOST_DEVICE inline bool clip_ray_to_box(const Ray& ray, const Box3f& box, float& t_near,
                                           float& t_far) {
  for (int axis = 0; axis < 3; ++axis) {
    const float d = ray.dir[axis];
    const float o = ray.origin[axis];
    if (d == 0.0f) {
      if (o < box.lo[axis] || o > box.hi[axis]) return false;
      continue;
    }
    const float inv = 1.0f / d;
    float t0 = (box.lo[axis] - o) * inv;
    float t1 = (box.hi[axis] - o) * inv;
    if (t0 > t1) {
      float tmp = t0;
      t0 = t1;
      t1 = tmp;
    }
    t_near = max_of(t_near, t0);
    t_far = min_of(t_far, t1);
    if (t_near > t_far) return false;
  }
  return true;
}

}  // namespace hv
