// Segment integral. Regimes (design §3.5), m = a + b/2 the mean optical depth:
//   D = 0 or both ends transparent    -> identity (exact zero contribution)
//   tau = +inf at either end          -> opaque: front = 1, back = 0, zeta = 0
//   m < 1/8 (the common, thin case)   -> 8-point Gauss-Legendre on e(u) = expm1(-E(u)), with
//                                        expm1 by a degree-10 Taylor polynomial: no libm call
//   m < 1                             -> the same quadrature with libm's expm1; both keep full
//                                        relative accuracy however thin
//   m >= 1, b = 0                     -> Psi = -expm1(-a) / a
//   m >= 1, b > 0                     -> erfcx form; b < 0 -> Dawson form; then subtract
// zeta below 1e-300 is flushed to 0.
#include "parz/sweep/integrate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "cerf_wrap.hpp"

namespace parz::sweep {
namespace {

// Gauss-Legendre, 8 points, mapped to [0, 1].
constexpr double kXi[4] = {0.1834346424956498049, 0.5255324099163289858, 0.7966664774136267396, 0.9602898564975362317};
constexpr double kW[4] = {0.3626837833783619830, 0.3137066458778872873, 0.2223810344533744706, 0.1012285362903762591};

constexpr double kThin = 0.125;

/// expm1(-x) for 0 <= x < 1/8: Taylor to degree 10 (the next term is below 1e-16 relative).
double neg_expm1_taylor(double x) {
  double p = -1.0 / 3628800;
  p = p * x + 1.0 / 362880;
  p = p * x - 1.0 / 40320;
  p = p * x + 1.0 / 5040;
  p = p * x - 1.0 / 720;
  p = p * x + 1.0 / 120;
  p = p * x - 1.0 / 24;
  p = p * x + 1.0 / 6;
  p = p * x - 1.0 / 2;
  p = p * x + 1.0;
  return -x * p;
}

/// 8-point Gauss-Legendre on e(u) = expm1(-E(u)), E(u) = a u + b u^2 / 2:
/// 1 - Psi = -sum w e, Psi - zeta = sum w (e - expm1(-m)). `em1(x)` computes expm1(-x).
template <class Em1>
PieceWeights quadrature(double a, double b, double m, Em1 em1) {
  const double em = em1(m);
  double front = 0, back = 0;
  for (int i = 0; i < 4; ++i) {
    for (const double u : {0.5 * (1 - kXi[i]), 0.5 * (1 + kXi[i])}) {
      const double e = em1(a * u + 0.5 * b * u * u);
      front -= 0.5 * kW[i] * e;
      back += 0.5 * kW[i] * (e - em);
    }
  }
  PieceWeights w;
  w.front = front;
  w.back = back;
  w.zeta = 1 + em;
  return w;
}

}  // namespace

double psi_closed_form(double a, double b) {
  const double m = a + 0.5 * b;
  const double zeta = std::exp(-m);
  if (b == 0) return a == 0 ? 1.0 : -std::expm1(-a) / a;
  if (b > 0) {
    const double r = std::sqrt(2 * b);
    return std::sqrt(std::numbers::pi / (2 * b)) * (erfcx(a / r) - zeta * erfcx((a + b) / r));
  }
  const double beta = -b;
  const double r = std::sqrt(2 * beta);
  return std::sqrt(2 / beta) * (dawson(a / r) - zeta * dawson((a + b) / r));
}

PieceWeights piece_weights(double a, double b) {
  PieceWeights w;
  const double a_back = a + b;  // tau_b * D
  if (std::isinf(a) || std::isinf(a_back) || std::isnan(b)) {
    w.front = 1;
    w.back = 0;
    w.zeta = 0;
    return w;
  }
  if (a == 0 && a_back == 0) return w;  // transparent piece: exactly nothing
  const double m = a + 0.5 * b;
  // the common thin case with expm1(-x) by its Taylor polynomial (no libm call), else libm's
  if (m < kThin) return quadrature(a, b, m, neg_expm1_taylor);
  if (m < 1) return quadrature(a, b, m, [](double x) { return std::expm1(-x); });
  w.zeta = m > 690 ? 0.0 : std::exp(-m);
  if (w.zeta < 1e-300) w.zeta = 0;
  const double psi = psi_closed_form(a, b);
  w.front = 1 - psi;
  w.back = std::max(0.0, psi - w.zeta);
  return w;
}

SegmentColor integrate_segment(const TransferFunction& tf, double s_f, double s_b, double D) {
  SegmentColor out;
  if (!(D > 0)) return out;
  // Split points strictly inside (s_f, s_b), in front-to-back order.
  const auto& cs = tf.control_scalars();
  const double lo = std::min(s_f, s_b), hi = std::max(s_f, s_b);
  auto first = std::upper_bound(cs.begin(), cs.end(), lo);
  auto last = std::lower_bound(cs.begin(), cs.end(), hi);
  const double ds = s_b - s_f;
  double s0 = s_f, u0 = 0, T = 1;
  double tau0 = tf.tau(s0);
  std::array<double, 3> L0 = tf.rgb(s0);
  const std::ptrdiff_t n = first < last ? last - first : 0;
  for (std::ptrdiff_t p = 0; p <= n; ++p) {
    double s1, u1;
    if (p == n) {
      s1 = s_b;
      u1 = 1;
    } else {
      s1 = ds > 0 ? first[p] : first[n - 1 - p];
      u1 = (s1 - s_f) / ds;
    }
    const double tau1 = tf.tau(s1);
    const std::array<double, 3> L1 = tf.rgb(s1);
    const double len = D * (u1 - u0);
    if ((tau0 > 0 || tau1 > 0) && len > 0) {
      const PieceWeights w = piece_weights(tau0 * len, (tau1 - tau0) * len);
      for (int c = 0; c < 3; ++c) out.rgb[c] += T * (L0[c] * w.front + L1[c] * w.back);
      T *= w.zeta;
    }
    s0 = s1;
    u0 = u1;
    tau0 = tau1;
    L0 = L1;
  }
  out.zeta = T;
  return out;
}

}  // namespace parz::sweep
