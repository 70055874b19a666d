// The segment integral (design §3.5) against an independent long-double quadrature, in every
// regime, plus the known failures of the common float formulas that the kernel must avoid.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "parz/sweep/integrate.hpp"
#include "support/integral_reference.hpp"

using namespace parz::sweep;

namespace {

using parz::test::reference_weights;

double rel(double got, long double want) {
  if (want == 0) return std::abs(got);
  return static_cast<double>(std::abs(static_cast<long double>(got) - want) / std::abs(want));
}

}  // namespace

TEST_CASE("piece weights match a long-double reference in every regime", "[stability][integrate]") {
  // 1e-13: the design's check against 40-digit arithmetic found 2e-15; the margin absorbs the
  // reference's own long-double error and regime boundaries.
  const double tol = 1e-13;
  int checked = 0;
  for (double a : {1e-9, 3e-8, 1e-5, 0.1, 0.3, 0.999, 1.001, 7.0, 1e3, 1e12}) {
    for (double r : {0.0, 1e-12, -1e-12, 1e-8, -1e-8, 1e-6, -1e-6, 1e-4, -1e-4, -1.0, 9.0}) {
      const double b = a * r;  // tau_b = tau_f (1 + r)
      INFO("a = tau_f D = " << a << ", tau_b / tau_f - 1 = " << r);
      const PieceWeights w = piece_weights(a, b);
      const auto ref = reference_weights(a, b);
      CHECK(rel(w.front, ref.front) < tol);
      CHECK(rel(w.back, ref.back) < tol);
      if (ref.zeta < 1e-300) CHECK(w.zeta == 0);  // flushed to 0 below 1e-300 (design §3.5)
      else CHECK(rel(w.zeta, ref.zeta) < tol);
      CHECK(w.front >= 0);
      CHECK(w.back >= 0);
      ++checked;
    }
  }
  CHECK(checked == 110);
}

TEST_CASE("steep pieces: tau from 0 to its peak, or from its peak to 0, in every regime", "[stability][integrate]") {
  // A threshold transfer function's ramp puts whole segments on a steep slope: tau_f = 0 and
  // tau_b = 2m/D, or the reverse, a = 2m and b = -2m (the grid above and the bench sampled
  // slopes of at most 10%). The rule's error grows with the slope: 8 Gauss-Legendre points
  // left 2.2e-13 at m = 0.999, a = 2m (an mpmath check), so m >= 1/2 takes 10. 1e-14 is 6x
  // the worst this grid finds with it (1.6e-15, above m = 1) and 20x below the old error.
  double worst = 0;
  for (double m : {0.001, 0.03, 0.0624, 0.0626, 0.124, 0.126, 0.249, 0.251, 0.499, 0.501, 0.7, 0.9, 0.999, 0.99999,
                   1.0001, 1.5, 3.0, 30.0, 700.0})  // and the closed forms above m = 1
    for (int i = 0; i <= 16; ++i) {
      const double a = 2 * m * i / 16, b = 2 * (m - a);
      INFO("m = " << m << ", a = " << a << ", b = " << b);
      const PieceWeights w = piece_weights(a, b);
      const auto ref = reference_weights(a, b);
      CHECK(rel(w.front, ref.front) < 1e-14);
      CHECK(rel(w.back, ref.back) < 1e-14);
      if (ref.zeta < 1e-300) CHECK(w.zeta == 0);  // flushed to 0 below 1e-300 (design §3.5)
      else CHECK(rel(w.zeta, ref.zeta) < 1e-14);
      worst = std::max({worst, rel(w.front, ref.front), rel(w.back, ref.back)});
    }
  INFO("worst relative error " << worst);
  CHECK(worst > 0);  // the reference is independent: it never agrees to the last bit everywhere
}

TEST_CASE("the weights are continuous across the regime switch and in tau_b", "[stability][integrate]") {
  // m = 1/16: 6 to 8 quadrature nodes; 1/8, 1/4: where the quadrature's expm1 takes one more
  // doubling; 1/2: one more doubling and 8 to 10 nodes. Either side of each switch must agree
  // with the long-double reference, and with each other; b = +-0.1 puts tau_b at 9x and 1/9
  // of tau_f at m = 1/16.
  for (double m : {0.0625, 0.125, 0.25, 0.5})
    for (double b : {0.0, 0.05, -0.05, 0.1, -0.1}) {
      const double a0 = m - b / 2;
      INFO("m = " << m << ", b = " << b);
      const double as[2] = {std::nextafter(a0, 0.0), std::nextafter(a0, 2.0)};
      const PieceWeights below = piece_weights(as[0], b);
      const PieceWeights above = piece_weights(as[1], b);
      CHECK(std::abs(below.front - above.front) < 1e-15);
      CHECK(std::abs(below.back - above.back) < 1e-15);
      for (int side = 0; side < 2; ++side) {
        const PieceWeights w = side ? above : below;
        const auto ref = reference_weights(as[side], b);
        CHECK(rel(w.front, ref.front) < 1e-14);
        CHECK(rel(w.back, ref.back) < 1e-14);
        CHECK(rel(w.zeta, ref.zeta) < 1e-14);
      }
    }
  for (double b : {0.0, 0.5, -0.5}) {
    const double a0 = 1 - b / 2;  // m = 1 exactly: the switch between quadrature and closed forms
    const PieceWeights below = piece_weights(std::nextafter(a0, 0.0), b);
    const PieceWeights above = piece_weights(std::nextafter(a0, 2.0), b);
    CHECK(std::abs(below.front - above.front) < 1e-14);
    CHECK(std::abs(below.back - above.back) < 1e-14);
  }
  const double a = 2.5;
  for (double r = 1e-12; r <= 1e-4; r *= 10) {
    const PieceWeights lo = piece_weights(a, -a * r), mid = piece_weights(a, 0), hi = piece_weights(a, a * r);
    CHECK(std::abs(lo.back - mid.back) <= 2 * a * r * mid.back + 1e-15);
    CHECK(std::abs(hi.back - mid.back) <= 2 * a * r * mid.back + 1e-15);
  }
}

TEST_CASE("infinite tau, zero and tiny lengths, equal end scalars", "[stability][integrate]") {
  const double inf = std::numeric_limits<double>::infinity();
  for (auto [a, b] : {std::pair{inf, 0.0}, std::pair{1.0, inf}, std::pair{inf, -inf}, std::pair{inf, inf}}) {
    const PieceWeights w = piece_weights(a, b);
    CHECK(w.zeta == 0);  // opaque, never NaN
    CHECK(w.front == 1);
    CHECK(w.back == 0);
  }
  const TransferFunction tf({{0, 0.2, 0.4, 0.6}, {1, 1, 1, 1}}, {{0, 0.1}, {0.5, 0.9}, {1, 0.3}});
  const SegmentColor zero = integrate_segment(tf, 0.2, 0.8, 0.0);
  CHECK(zero.zeta == 1);
  CHECK(zero.rgb[0] == 0);
  const SegmentColor tiny = integrate_segment(tf, 0.2, 0.8, 1e-300);
  CHECK(std::isfinite(tiny.rgb[0]));
  CHECK(tiny.rgb[0] >= 0);
  CHECK(tiny.zeta == 1);
  // s_f = s_b: constant colour and tau, the exact answer L (1 - exp(-tau D))
  const double s = 0.3, D = 0.7;
  const SegmentColor eq = integrate_segment(tf, s, s, D);
  const double want = tf.rgb(s)[1] * -std::expm1(-tf.tau(s) * D);
  CHECK(std::abs(eq.rgb[1] - want) <= 1e-15 * want);
  CHECK(std::abs(eq.zeta - std::exp(-tf.tau(s) * D)) < 1e-16);
}

TEST_CASE("values one ulp either side of a control point give nearly the same segment", "[stability][integrate]") {
  const TransferFunction tf({{0, 0, 0, 0}, {0.5, 1, 0.5, 0}, {1, 0, 1, 1}}, {{0, 0}, {0.5, 0.7}, {1, 0.1}});
  for (double D : {1e-6, 0.3, 40.0}) {
    const SegmentColor below = integrate_segment(tf, std::nextafter(0.5, 0.0), 0.8, D);
    const SegmentColor at = integrate_segment(tf, 0.5, 0.8, D);
    const SegmentColor above = integrate_segment(tf, std::nextafter(0.5, 1.0), 0.8, D);
    for (int c = 0; c < 3; ++c) {
      CHECK(std::abs(below.rgb[c] - at.rgb[c]) <= 1e-12 * (at.rgb[c] + 1e-300));
      CHECK(std::abs(above.rgb[c] - at.rgb[c]) <= 1e-12 * (at.rgb[c] + 1e-300));
    }
    const SegmentColor end_below = integrate_segment(tf, 0.1, std::nextafter(0.5, 0.0), D);
    const SegmentColor end_above = integrate_segment(tf, 0.1, std::nextafter(0.5, 1.0), D);
    CHECK(std::abs(end_below.zeta - end_above.zeta) <= 1e-12);
  }
}

TEST_CASE("the common float formulas fail where ours do not", "[stability][integrate]") {
  // (1 - exp(-x)) / x in float is 0 for x in [1e-8, 2.9e-8] (100% error) and 2 just above
  // (exp rounds to the float below 1): never near the true 1 - x/2. Ours keeps 1 - x/2.
  for (double x : {1e-8, 2e-8, 3e-8}) {
    const float xf = static_cast<float>(x);
    const float naive = (1.0f - std::exp(-xf)) / xf;
    CHECK(std::abs(naive - 1.0f) > 0.9f);
    if (x < 2.9e-8) CHECK(naive == 0.0f);
    const PieceWeights w = piece_weights(x, 0);
    const double psi = 1 - w.front;
    CHECK(std::abs(psi - (1 - x / 2)) < 1e-15);
    CHECK(w.front / x == Approx(0.5).epsilon(1e-7));
  }
  // Compositing 4096 thin segments: double accumulation keeps the analytic answer, float drifts.
  const double a = 2e-4;
  const PieceWeights w = piece_weights(a, 0);
  double Cd = 0, Td = 1;
  float Cf = 0, Tf = 1;
  for (int i = 0; i < 4096; ++i) {
    Cd += Td * (w.front + w.back);
    Td *= w.zeta;
    Cf += Tf * static_cast<float>(w.front + w.back);
    Tf *= static_cast<float>(w.zeta);
  }
  const double want = -std::expm1(-4096 * a);
  const double err_d = std::abs(Cd - want) / want, err_f = std::abs(static_cast<double>(Cf) - want) / want;
  INFO("double error " << err_d << ", float error " << err_f);
  CHECK(err_d < 1e-12);
  CHECK(err_f > 1e3 * err_d);
}

TEST_CASE("tau and rgb by split interval match a plain table interpolation", "[unit][integrate]") {
  // An independent reference: search the control points, interpolate in tau (not alpha).
  const TransferFunction tf({{0, 0, 0.5, 1}, {10, 1, 0.25, 0}, {40, 0.5, 1, 0.5}},
                            {{5, 0}, {20, 0.3}, {30, 0.3}, {45, 1.0}}, 2.0);
  const std::vector<double> xs = {5, 20, 30, 45};
  std::vector<double> ys;
  for (double a : {0.0, 0.3, 0.3, TransferFunction::kMaxAlpha}) ys.push_back(-std::log1p(-a) / 2.0);
  auto ref_tau = [&](double s) {
    if (s <= xs.front()) return ys.front();
    if (s >= xs.back()) return ys.back();
    std::size_t i = 1;
    while (xs[i] <= s) ++i;
    if (s == xs[i - 1]) return ys[i - 1];
    const double t = (s - xs[i - 1]) / (xs[i] - xs[i - 1]);
    return ys[i - 1] + t * (ys[i] - ys[i - 1]);
  };
  auto ref_green = [&](double s) {
    const double cs[3] = {0, 10, 40}, g[3] = {0.5, 0.25, 1};
    if (s <= 0) return g[0];
    if (s >= 40) return g[2];
    const int i = s < 10 ? 1 : 2;
    if (s == cs[i - 1]) return g[i - 1];
    const double t = (s - cs[i - 1]) / (cs[i] - cs[i - 1]);
    return g[i - 1] + t * (g[i] - g[i - 1]);
  };
  std::vector<double> probes = {-1e300, -3, 0, 5, 10, 20, 30, 40, 45, 1e300};
  for (double s : std::vector<double>(probes)) {
    probes.push_back(std::nextafter(s, -1e308));
    probes.push_back(std::nextafter(s, 1e308));
  }
  for (int i = 0; i <= 500; ++i) probes.push_back(-2 + 0.1 * i);
  // The table multiplies by a precomputed reciprocal where the reference divides: a few ulps
  // apart inside a piece, and bit-equal at the control points and where the table is
  // constant, so zero opacity stays exactly zero (any_opacity relies on it).
  auto close = [](double got, double want) { return got == want || std::abs(got - want) <= 4e-16 * std::abs(want); };
  for (double s : probes) {
    INFO("s = " << s);
    CHECK(close(tf.tau(s), ref_tau(s)));
    CHECK(close(tf.rgb(s)[1], ref_green(s)));
    if (ref_tau(s) == 0) CHECK(tf.tau(s) == 0);
    CHECK(tf.tau(s) >= 0);
    const std::size_t iv = tf.interval(s);
    const auto& cs = tf.control_scalars();
    CHECK((iv == 0 || cs[iv - 1] <= s));
    CHECK((iv == cs.size() || s < cs[iv]));
  }
  for (std::size_t q = 0; q < tf.control_scalars().size(); ++q) {
    CHECK(tf.tau_at_split(q) == ref_tau(tf.control_scalars()[q]));
    CHECK(tf.rgb_at_split(q)[1] == ref_green(tf.control_scalars()[q]));
  }
  // a piece falling to zero opacity and zero colour: never below zero just before its end
  const TransferFunction fall({{0, 1, 1, 1}, {3, 0, 0, 0}}, {{0, 0.5}, {3, 0}}, 1.0);
  std::vector<double> near_end;
  for (int i = 0; i <= 230; ++i) near_end.push_back(0.013 * i);
  for (double s = 3, i = 0; i < 64; ++i) near_end.push_back(s = std::nextafter(s, 0.0));  // the last 64 doubles
  for (double s : near_end) {
    INFO("s = " << s);
    CHECK(fall.tau(s) >= 0);
    CHECK(fall.rgb(s)[0] >= 0);
  }
  CHECK(fall.tau(3) == 0);
}

TEST_CASE("a one-piece segment's colour is piece_weights' bit for bit, thin pieces included", "[unit][integrate]") {
  // The kernel's common case (integrate_inline.hpp) is one piece: its colour must be exactly
  // L_f front + L_b back and its transmittance zeta of piece_weights(), in every regime (on
  // both sides of m = 1/16, where the rule changes) and with a transparent end. A faster
  // path for any of these would have to keep these bits.
  const TransferFunction tf({{0, 0.2, 0.4, 0.6}, {1, 1, 0.5, 0.25}}, {{0, 0.1}, {0.5, 0.9}, {1, 0.3}});
  const TransferFunction clear_start({{0, 1, 1, 1}, {1, 0.5, 0.5, 0.5}}, {{0, 0}, {1, 0.8}});
  int checked = 0;
  auto check = [&](const TransferFunction& f, double s_f, double s_b, double D) {
    const std::size_t i = f.interval(s_f);
    REQUIRE(f.interval(s_b) == i);  // one piece
    const double tau0 = f.tau_in(i, s_f), tau1 = f.tau_in(i, s_b);
    const PieceWeights w = piece_weights(tau0 * D, (tau1 - tau0) * D);
    const auto L0 = f.colour_in<3>(i, s_f), L1 = f.colour_in<3>(i, s_b);
    const SegmentColor got = integrate_segment(f, s_f, s_b, D);
    INFO("s_f = " << s_f << ", s_b = " << s_b << ", D = " << D << ", m = " << 0.5 * (tau0 + tau1) * D);
    for (int c = 0; c < 3; ++c) CHECK(got.rgb[c] == L0[c] * w.front + L1[c] * w.back);
    CHECK(got.zeta == w.zeta);
    ++checked;
  };
  for (auto [s_f, s_b] : {std::pair{0.1, 0.4}, std::pair{0.4, 0.1}, std::pair{0.3, 0.3}, std::pair{0.6, 0.95}}) {
    const std::size_t i = tf.interval(s_f);
    const double mean_tau = 0.5 * (tf.tau_in(i, s_f) + tf.tau_in(i, s_b));
    const double at = (1.0 / 16) / mean_tau;  // m = 1/16, where piece_weights goes from 6 to 8 points
    for (double D : {1e-12, 1e-6, 1e-3, 0.01, 0.1, 0.5, 1.0, 3.0, 10.0}) check(tf, s_f, s_b, D);
    for (double D : {std::nextafter(at, 0.0), at, std::nextafter(at, 1.0), 0.5 * at, 2 * at}) check(tf, s_f, s_b, D);
  }
  for (double D : {1e-9, 0.05, 0.2, 1.0, 20.0}) check(clear_start, 0.0, 0.2, D);  // tau 0 at the front
  CHECK(checked == 61);
}
