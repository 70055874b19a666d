// Transfer function: piecewise-linear RGB and opacity over the scalar (design §3.2, §3.8).
// Opacity control points are converted once to extinction per world unit,
// tau = -log1p(-alpha) / unit_distance (alpha clamped to 1 - 2^-40), and tau, not alpha, is
// interpolated linearly between control points; beyond the end points values are constant.
// Immutable after prepare(); safe to share across threads.
#pragma once
#include <algorithm>
#include <array>
#include <cstddef>
#include <vector>

namespace parz::sweep {

class TransferFunction {
 public:
  struct ColorPoint {
    double s, r, g, b;
  };
  struct OpacityPoint {
    double s, alpha;
  };

  TransferFunction() = default;
  /// Validates (finite values, alpha in [0,1], colours >= 0, unit_distance > 0, at least one
  /// point each) and derives the tau table; throws InputError naming the bad entry.
  TransferFunction(std::vector<ColorPoint> color, std::vector<OpacityPoint> opacity, double unit_distance = 1.0);

  /// The thesis's scalar range: opacity 0 below `threshold`, rising (tau linear) to
  /// max_opacity at data_max; grey colour (s - data_min) / (data_max - data_min).
  static TransferFunction threshold(double threshold, double max_opacity, double data_min, double data_max,
                                    double unit_distance = 1.0);

  /// Extinction per world unit at s (0 outside the opacity support).
  double tau(double s) const;
  std::array<double, 3> rgb(double s) const;
  /// True when some s in [min(lo,hi), max(lo,hi)] has tau(s) > 0: exact for this
  /// piecewise-linear function, so cells it calls inactive contribute exactly nothing.
  bool any_opacity(double lo, double hi) const;
  /// Sorted, de-duplicated scalars of all control points (where segments are split).
  const std::vector<double>& control_scalars() const { return splits_; }

  /// The split interval holding s: control_scalars()[i-1] <= s < control_scalars()[i], with
  /// 0 before the first split and control_scalars().size() from the last one on. Inside an
  /// interval tau and the colour are each one linear function.
  std::size_t interval(double s) const {
    std::size_t i = 0;
    while (i < splits_.size() && splits_[i] <= s) ++i;  // a handful of splits: a scan beats a search
    return i;
  }
  /// tau(s) and rgb(s) for s in interval i, without a search; tau(s) is tau_in(interval(s), s).
  double tau_in(std::size_t i, double s) const { return spans_[i].tau.at(s)[0]; }
  std::array<double, 3> rgb_in(std::size_t i, double s) const { return spans_[i].rgb.at(s); }
  /// tau and rgb at control_scalars()[i], precomputed.
  double tau_at_split(std::size_t i) const { return split_tau_[i]; }
  const std::array<double, 3>& rgb_at_split(std::size_t i) const { return split_rgb_[i]; }

  /// True when every colour control point has r == g == b: then the three channels are the
  /// same arithmetic on the same numbers, and rgb(s) holds one value three times, bit for bit.
  bool grey() const { return grey_; }
  /// The first N channels of rgb_in() and rgb_at_split(), computed alone (the same bits):
  /// N = 3 is the colour, N = 1 a grey transfer function's one channel.
  template <std::size_t N>
  std::array<double, N> colour_in(std::size_t i, double s) const {
    return spans_[i].rgb.template at<N>(s);
  }
  template <std::size_t N>
  std::array<double, N> colour_at_split(std::size_t i) const {
    std::array<double, N> y;
    for (std::size_t c = 0; c < N; ++c) y[c] = split_rgb_[i][c];
    return y;
  }

  const std::vector<ColorPoint>& color_points() const { return color_; }
  const std::vector<OpacityPoint>& opacity_points() const { return opacity_; }
  double unit_distance() const { return unit_; }

  static constexpr double kMaxAlpha = 1.0 - 0x1p-40;

 private:
  std::vector<ColorPoint> color_;
  std::vector<OpacityPoint> opacity_;
  std::vector<double> tau_s_, tau_v_;  // opacity control points as (s, tau)
  std::vector<double> splits_;
  std::vector<std::array<double, 2>> zero_;  // closed, disjoint, sorted intervals where tau == 0

  /// One linear piece y0 + t (y1 - y0), t = (s - x0) / (x1 - x0), of a table with N channels,
  /// or a constant (beyond the end points); y0 exactly at s = x0. The division is a
  /// multiplication by the precomputed 1 / (x1 - x0): the segment integral evaluates four of
  /// these per segment.
  template <std::size_t N>
  struct Linear {
    double x0 = 0, inv_dx = 0;
    std::array<double, N> y0{}, dy{};
    bool constant = true;
    /// The first M channels at s (each channel's arithmetic is its own: the same bits for
    /// any M).
    template <std::size_t M = N>
    std::array<double, M> at(double s) const {
      static_assert(M <= N);
      std::array<double, M> y;
      if (constant || s == x0) {
        for (std::size_t c = 0; c < M; ++c) y[c] = y0[c];
        return y;
      }
      // t <= 1, as the quotient would be: keeps tau and colours >= 0 on a piece falling to 0
      const double t = std::min((s - x0) * inv_dx, 1.0);
      for (std::size_t c = 0; c < M; ++c) y[c] = y0[c] + t * dy[c];
      return y;
    }
  };
  struct Span {
    Linear<1> tau;
    Linear<3> rgb;
  };
  std::vector<Span> spans_;  // one per split interval: splits_.size() + 1
  std::vector<double> split_tau_;
  std::vector<std::array<double, 3>> split_rgb_;
  double unit_ = 1.0;
  bool grey_ = false;
};

}  // namespace parz::sweep
