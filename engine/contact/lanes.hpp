#pragma once
// The lane type every contact law is written over (docs/contact-laws.md
// "Writing a law: the linear spring, a worked example"): one contact's vectors as three
// doubles, and the few operations the laws use. The scalar force loop calls a law on one
// contact; the batched pair kernel (pair_batch.hpp) calls the same law on every lane of a
// loop the compiler vectorises over contacts — one text, two instantiations, the way
// HOOMD-blue compiles one pair evaluator for host and device. Laws are branch-free where a lane could go either way
// (`select`), so the vectoriser has no control flow to refuse.
//
// Why not Eigen::Vector3d: Eigen's fixed-size expressions vectorise within one vector (its
// three components), not across contacts, and GCC does not fold them into an outer
// `omp simd` loop; three named doubles it does.
#include <Eigen/Core>
#include <cmath>
#include <string_view>

namespace granudamp {

using Vec3 = Eigen::Vector3d;

struct Lane3 {
  double x, y, z;
};

[[gnu::always_inline]] inline Lane3 lane(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
[[gnu::always_inline]] inline Vec3 vec(const Lane3& v) { return {v.x, v.y, v.z}; }

[[gnu::always_inline]] inline Lane3 operator+(const Lane3& a, const Lane3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
[[gnu::always_inline]] inline Lane3 operator-(const Lane3& a, const Lane3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
[[gnu::always_inline]] inline Lane3 operator-(const Lane3& a) { return {-a.x, -a.y, -a.z}; }
[[gnu::always_inline]] inline Lane3 operator*(double s, const Lane3& a) {
  return {s * a.x, s * a.y, s * a.z};
}
[[gnu::always_inline]] inline Lane3 operator/(const Lane3& a, double s) {
  return {a.x / s, a.y / s, a.z / s};
}
[[gnu::always_inline]] inline double dot(const Lane3& a, const Lane3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
[[gnu::always_inline]] inline double squared_norm(const Lane3& a) { return dot(a, a); }
[[gnu::always_inline]] inline Lane3 cross(const Lane3& a, const Lane3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
// a where the condition holds, else b: both computed, one kept (a vector blend).
[[gnu::always_inline]] inline double select(bool c, double a, double b) { return c ? a : b; }
[[gnu::always_inline]] inline Lane3 select(bool c, const Lane3& a, const Lane3& b) {
  return {c ? a.x : b.x, c ? a.y : b.y, c ? a.z : b.z};
}

// Effective radius and mass of a contact with their roots, which every law takes (computed
// once per radius pair where the bed is monodisperse). No default values: the force loop
// makes one per contact only in polydisperse beds.
struct ContactScale {
  double R_star_m, m_star_kg, sqrt_R_star, quarter_R_star, sqrt_m_star;
  static ContactScale of(double R_star_m, double m_star_kg) {
    ContactScale s;
    s.R_star_m = R_star_m;
    s.m_star_kg = m_star_kg;
    s.sqrt_R_star = std::sqrt(R_star_m);
    s.quarter_R_star = std::sqrt(s.sqrt_R_star);
    s.sqrt_m_star = std::sqrt(m_star_kg);
    return s;
  }
};

// What a run's scene asks of the laws, from which the force loop's instantiation is picked
// (laws.hpp): each law says whether it is the one chosen (`chosen`).
struct LawChoice {
  std::string_view normal_law = "hertz";  // a normal law's scene word
  bool damped = false;                    // some alpha is not 0
  bool clip = true;                       // contact.normal_tension: clip
  bool friction = false, rotation = false, rolling_resistance = false;  // effects
};

}  // namespace granudamp
