#include "parz/sweep/transfer_function.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "parz/base/error.hpp"

namespace parz::sweep {
namespace {

[[noreturn]] void bad(const std::string& where, const std::string& what) {
  throw InputError("transfer_function." + where + ": " + what);
}

}  // namespace

TransferFunction::TransferFunction(std::vector<ColorPoint> color, std::vector<OpacityPoint> opacity,
                                   double unit_distance)
    : color_(std::move(color)), opacity_(std::move(opacity)), unit_(unit_distance) {
  if (!(std::isfinite(unit_) && unit_ > 0))
    bad("unit_distance", "must be positive and finite, got " + std::to_string(unit_));
  if (color_.empty()) bad("color", "needs at least one control point [s, r, g, b]");
  if (opacity_.empty()) bad("opacity", "needs at least one control point [s, alpha]");
  for (std::size_t i = 0; i < color_.size(); ++i) {
    const auto& c = color_[i];
    if (!std::isfinite(c.s) || !std::isfinite(c.r) || !std::isfinite(c.g) || !std::isfinite(c.b))
      bad("color[" + std::to_string(i) + "]", "values must be finite");
    if (c.r < 0 || c.g < 0 || c.b < 0) bad("color[" + std::to_string(i) + "]", "colours must be >= 0");
  }
  for (std::size_t i = 0; i < opacity_.size(); ++i) {
    const auto& o = opacity_[i];
    if (!std::isfinite(o.s) || !std::isfinite(o.alpha))
      bad("opacity[" + std::to_string(i) + "]", "values must be finite");
    if (o.alpha < 0 || o.alpha > 1)
      bad("opacity[" + std::to_string(i) + "]", "alpha " + std::to_string(o.alpha) + " outside [0, 1]");
  }
  grey_ = std::all_of(color_.begin(), color_.end(), [](const ColorPoint& c) { return c.r == c.g && c.g == c.b; });
  std::stable_sort(color_.begin(), color_.end(), [](auto& a, auto& b) { return a.s < b.s; });
  std::stable_sort(opacity_.begin(), opacity_.end(), [](auto& a, auto& b) { return a.s < b.s; });
  for (std::size_t i = 1; i < color_.size(); ++i)
    if (color_[i].s == color_[i - 1].s) bad("color", "two control points at s = " + std::to_string(color_[i].s));
  for (std::size_t i = 1; i < opacity_.size(); ++i)
    if (opacity_[i].s == opacity_[i - 1].s)
      bad("opacity", "two control points at s = " + std::to_string(opacity_[i].s));
  for (const auto& o : opacity_) {
    tau_s_.push_back(o.s);
    tau_v_.push_back(-std::log1p(-std::min(o.alpha, kMaxAlpha)) / unit_);
  }
  // Closed intervals where tau is exactly 0: interpolation between two zero points gives
  // 0 + t * 0 = 0 bit for bit, so any_opacity below is exact for what tau() computes.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::array<double, 2>> z;
  const std::size_t m = tau_s_.size();
  if (tau_v_[0] == 0) z.push_back({-inf, tau_s_[0]});
  for (std::size_t i = 0; i < m; ++i) {
    if (tau_v_[i] == 0) z.push_back({tau_s_[i], tau_s_[i]});
    if (i + 1 < m && tau_v_[i] == 0 && tau_v_[i + 1] == 0) z.push_back({tau_s_[i], tau_s_[i + 1]});
  }
  if (tau_v_[m - 1] == 0) z.push_back({tau_s_[m - 1], inf});
  std::sort(z.begin(), z.end());
  for (const auto& iv : z) {
    if (!zero_.empty() && iv[0] <= zero_.back()[1]) zero_.back()[1] = std::max(zero_.back()[1], iv[1]);
    else zero_.push_back(iv);
  }
  for (const auto& c : color_) splits_.push_back(c.s);
  for (const auto& o : opacity_) splits_.push_back(o.s);
  std::sort(splits_.begin(), splits_.end());
  splits_.erase(std::unique(splits_.begin(), splits_.end()), splits_.end());
  // Split interval i starts at lo = splits_[i-1] (-inf for i = 0). Every control point is a
  // split, so the whole interval lies in one piece of each table: before the first point and
  // from the last one on the table is constant, else it is the piece [x_{j-1}, x_j) holding lo.
  auto piece = [](std::size_t i, double lo, std::size_t count, auto x, auto y) {
    Linear<std::tuple_size_v<decltype(y(0))>> p;
    if (i == 0 || lo < x(0)) {  // before the table's first point
      p.y0 = y(0);
      return p;
    }
    if (lo >= x(count - 1)) {  // from its last point on
      p.y0 = y(count - 1);
      return p;
    }
    std::size_t j = 1;
    while (x(j) <= lo) ++j;  // x(j-1) <= lo < x(j)
    p.constant = false;
    p.x0 = x(j - 1);
    p.inv_dx = 1.0 / (x(j) - x(j - 1));
    p.y0 = y(j - 1);
    const auto y1 = y(j);
    for (std::size_t c = 0; c < y1.size(); ++c) p.dy[c] = y1[c] - p.y0[c];
    return p;
  };
  for (std::size_t i = 0; i <= splits_.size(); ++i) {
    const double lo = i == 0 ? -inf : splits_[i - 1];
    Span sp;
    sp.tau = piece(
        i, lo, tau_s_.size(), [&](std::size_t j) { return tau_s_[j]; },
        [&](std::size_t j) { return std::array<double, 1>{tau_v_[j]}; });
    sp.rgb = piece(
        i, lo, color_.size(), [&](std::size_t j) { return color_[j].s; },
        [&](std::size_t j) {
          return std::array<double, 3>{color_[j].r, color_[j].g, color_[j].b};
        });
    spans_.push_back(sp);
  }
  for (const double s : splits_) {
    split_tau_.push_back(tau(s));
    split_rgb_.push_back(rgb(s));
  }
}

TransferFunction TransferFunction::threshold(double threshold, double max_opacity, double data_min, double data_max,
                                             double unit_distance) {
  if (!std::isfinite(threshold)) bad("threshold", "must be finite");
  if (!(max_opacity >= 0 && max_opacity <= 1))
    bad("max_opacity", "must be in [0, 1], got " + std::to_string(max_opacity));
  const double lo = data_min, hi = data_max > data_min ? data_max : data_min + 1;
  std::vector<ColorPoint> c = {{lo, 0, 0, 0}, {hi, 1, 1, 1}};
  std::vector<OpacityPoint> o;
  if (threshold >= hi) {
    o = {{lo, 0}, {hi, 0}};  // nothing reaches the threshold: fully transparent
  } else if (threshold <= lo) {
    o = {{lo, 0}, {hi, max_opacity}};
  } else {
    o = {{lo, 0}, {threshold, 0}, {hi, max_opacity}};
  }
  return TransferFunction(std::move(c), std::move(o), unit_distance);
}

double TransferFunction::tau(double s) const { return tau_in(interval(s), s); }

std::array<double, 3> TransferFunction::rgb(double s) const { return rgb_in(interval(s), s); }

bool TransferFunction::any_opacity(double lo, double hi) const {
  if (lo > hi) std::swap(lo, hi);
  // the last zero interval starting at or before lo is the only one that can contain [lo, hi]
  auto it = std::upper_bound(zero_.begin(), zero_.end(), lo,
                             [](double v, const std::array<double, 2>& iv) { return v < iv[0]; });
  if (it == zero_.begin()) return true;
  --it;
  return !(lo >= (*it)[0] && hi <= (*it)[1]);
}

}  // namespace parz::sweep
