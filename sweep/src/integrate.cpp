// Segment integral. Regimes (design §3.5), m = a + b/2 the mean optical depth:
//   D = 0 or both ends transparent    -> identity (exact zero contribution)
//   tau = +inf at either end          -> opaque: front = 1, back = 0, zeta = 0
//   m < 1 (the common case)           -> Gauss-Legendre on e(u) = expm1(-E(u)), 6 points below
//                                        m = 1/16, 8 to 1/2 and 10 above, with expm1 by a degree-10
//                                        Taylor polynomial below 1/8 and up to three doublings
//                                        above: no libm call, full relative accuracy however thin
//   m >= 1, b = 0                     -> Psi = -expm1(-a) / a
//   m >= 1, b > 0                     -> erfcx form; b < 0 -> Dawson form; then subtract
// zeta below 1e-300 is flushed to 0.
#include "parz/sweep/integrate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "cerf_wrap.hpp"
#include "integrate_inline.hpp"

namespace parz::sweep {
namespace {

/// A Gauss-Legendre rule on [0, 1]: nodes in the order (1 - xi_i)/2, (1 + xi_i)/2, and the
/// weights halved (exact: a power of two), from the positive nodes xi and weights of [-1, 1].
template <std::size_t N>
struct Rule {
  std::array<double, N> node, half_w;
  constexpr Rule(const std::array<double, N / 2>& xi, const std::array<double, N / 2>& w) : node{}, half_w{} {
    for (std::size_t i = 0; i < N / 2; ++i) {
      node[2 * i] = 0.5 * (1 - xi[i]);
      node[2 * i + 1] = 0.5 * (1 + xi[i]);
      half_w[2 * i] = half_w[2 * i + 1] = 0.5 * w[i];
    }
  }
};
constexpr Rule<8> kGL8({0.1834346424956498049, 0.5255324099163289858, 0.7966664774136267396, 0.9602898564975362317},
                       {0.3626837833783619830, 0.3137066458778872873, 0.2223810344533744706, 0.1012285362903762591});
// 10 points from m = 1/2 on: a steep piece (tau from 0 to its peak across the segment, or the
// reverse, |b| up to 2m) left 8 points a relative error of 2.2e-13 at m = 0.999 and 7.8e-16 at
// 1/2; 10 leave 1.3e-17 there (mpmath, 40 digits; tests: "steep pieces").
constexpr Rule<10> kGL10({0.1488743389816312108848, 0.4333953941292471907993, 0.6794095682990244062343,
                          0.8650633666889845107321, 0.9739065285171717200780},
                         {0.2955242247147528701739, 0.2692667193099963550912, 0.2190863625159820439955,
                          0.1494513491505805931458, 0.0666713443086881375936});
// 6 points are enough below m = 1/16, where the integrand's 12th derivative is below 1e-3
// and the rule's error below 1e-19.
constexpr Rule<6> kGL6({0.2386191860831969086, 0.6612093864662645136, 0.9324695142031520279},
                       {0.4679139345726910473, 0.3607615730481386076, 0.1713244923791703450});

constexpr double kThin = 0.125;
constexpr double kVeryThin = 0.0625;

/// Pairwise sum of v[Lo, Hi): log2 dependent additions instead of Hi - Lo.
template <std::size_t Lo, std::size_t Hi, std::size_t N>
inline double pairwise(const std::array<double, N>& v) {
  if constexpr (Hi - Lo == 1) {
    return v[Lo];
  } else {
    constexpr std::size_t mid = Lo + (Hi - Lo) / 2;
    return pairwise<Lo, mid>(v) + pairwise<mid, Hi>(v);
  }
}

/// expm1(-x) for 0 <= x < 1/8: Taylor to degree 10 (the next term is below 1e-16 relative),
/// -x (1 - x/2 + x^2/6 - ... - x^9/10!), the bracket by Estrin's scheme: pairs, then x^2,
/// x^4 and x^8, four dependent steps where Horner takes nine.
inline double neg_expm1_taylor(double x) {
  const double x2 = x * x, x4 = x2 * x2, x8 = x4 * x4;
  const double p01 = 1.0 - x * (1.0 / 2), p23 = 1.0 / 6 - x * (1.0 / 24);
  const double p45 = 1.0 / 120 - x * (1.0 / 720), p67 = 1.0 / 5040 - x * (1.0 / 40320);
  const double p89 = 1.0 / 362880 - x * (1.0 / 3628800);
  const double p03 = p01 + x2 * p23, p47 = p45 + x2 * p67;
  return -x * ((p03 + x4 * p47) + x8 * p89);
}

/// Gauss-Legendre on e(u) = expm1(-E(u)), E(u) = a u + b u^2 / 2, for m < 1 (6 nodes below
/// m = 1/16, 8 below 1/2, else 10): 1 - Psi = -sum w e, Psi - zeta = sum w (e - expm1(-m)). All values of
/// expm1(-x) (the nodes and m; every node has E <= m) come from the Taylor polynomial at
/// x / 2^H < 1/8 (the caller picks H) and H doublings expm1(-2y) = e (e + 2), e = expm1(-y), which keep the
/// relative accuracy (a few ulps in all). No libm call, no branch per node: the loops vectorise.
template <std::size_t N, int H>
PieceWeights quadrature(const Rule<N>& rule, double a, double b, double m) {
  constexpr double scale = H == 0 ? 1.0 : (H == 1 ? 0.5 : (H == 2 ? 0.25 : 0.125));  // exact
  std::array<double, N + 1> e;
  for (std::size_t i = 0; i < N; ++i) e[i] = a * rule.node[i] + 0.5 * b * rule.node[i] * rule.node[i];
  e[N] = m;
  for (double& x : e) x = neg_expm1_taylor(x * scale);
  for (int r = 0; r < H; ++r)
    for (double& x : e) x = x * (x + 2);
  const double em = e[N];
  std::array<double, N> f, g;
  for (std::size_t i = 0; i < N; ++i) {
    f[i] = rule.half_w[i] * e[i];
    g[i] = rule.half_w[i] * (e[i] - em);
  }
  PieceWeights w;
  w.front = -pairwise<0, N>(f);
  w.back = pairwise<0, N>(g);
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

// Out of line and whole: GCC otherwise splits off the checks above the quadrature
// (partial inlining), and a call from the kernel's other files then pays a second call to
// the split-off body (measured: docs/results.md).
[[gnu::noinline]] PieceWeights piece_weights(double a, double b) {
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
  // m < 1, the common case: H doublings where m / 2^H < 1/8. H is a template parameter, so
  // each case's doublings are unrolled, with no loop exit to predict (docs/results.md); the
  // same operations, the same bits
  if (m < kVeryThin) return quadrature<6, 0>(kGL6, a, b, m);
  if (m < kThin) return quadrature<8, 0>(kGL8, a, b, m);
  if (m < 2 * kThin) return quadrature<8, 1>(kGL8, a, b, m);
  if (m < 4 * kThin) return quadrature<8, 2>(kGL8, a, b, m);
  if (m < 1) return quadrature<10, 3>(kGL10, a, b, m);
  w.zeta = m > 690 ? 0.0 : std::exp(-m);
  if (w.zeta < 1e-300) w.zeta = 0;
  const double psi = psi_closed_form(a, b);
  w.front = 1 - psi;
  w.back = std::max(0.0, psi - w.zeta);
  return w;
}

template <std::size_t N>
SegmentColour<N> detail::integrate_segment_split(const TransferFunction& tf, double s_f, double s_b, double D,
                                                 std::size_t i_f, std::size_t i_b) {
  // The split points strictly inside (s_f, s_b), in front-to-back order, are the control
  // scalars from interval(lo) on, up to (not at) hi.
  SegmentColour<N> out;
  const bool up = s_b > s_f;
  const std::size_t i_lo = up ? i_f : i_b, i_hi = up ? i_b : i_f;
  const double hi = up ? s_b : s_f;
  const auto& cs = tf.control_scalars();
  std::size_t n = i_hi - i_lo;  // splits with index i_lo .. i_hi-1 lie in (lo, hi]
  if (n > 0 && cs[i_hi - 1] == hi) --n;
  const double ds = s_b - s_f;
  double u0 = 0, T = 1;
  double tau0 = tf.tau_in(i_f, s_f);
  std::array<double, N> L0 = tf.colour_in<N>(i_f, s_f);
  for (std::size_t p = 0; p <= n; ++p) {
    double u1, tau1;
    std::array<double, N> L1;
    if (p == n) {
      u1 = 1;
      tau1 = tf.tau_in(i_b, s_b);
      L1 = tf.colour_in<N>(i_b, s_b);
    } else {
      const std::size_t q = up ? i_lo + p : i_lo + n - 1 - p;
      u1 = (cs[q] - s_f) / ds;
      tau1 = tf.tau_at_split(q);
      L1 = tf.colour_at_split<N>(q);
    }
    const double len = D * (u1 - u0);
    if ((tau0 > 0 || tau1 > 0) && len > 0) {
      const PieceWeights w = piece_weights(tau0 * len, (tau1 - tau0) * len);
      for (std::size_t c = 0; c < N; ++c) out.rgb[c] += T * (L0[c] * w.front + L1[c] * w.back);
      T *= w.zeta;
    }
    u0 = u1;
    tau0 = tau1;
    L0 = L1;
  }
  out.zeta = T;
  return out;
}

template SegmentColour<1> detail::integrate_segment_split<1>(const TransferFunction&, double, double, double,
                                                             std::size_t, std::size_t);
template SegmentColour<3> detail::integrate_segment_split<3>(const TransferFunction&, double, double, double,
                                                             std::size_t, std::size_t);

SegmentColor integrate_segment(const TransferFunction& tf, double s_f, double s_b, double D) {
  return detail::integrate_segment_inline(tf, s_f, s_b, D);
}

}  // namespace parz::sweep
