// The cost model: look-up tables over a profile's measurements, the fit, and predictions.
#include "parz/analysis/cost_model.hpp"
#include "parz/base/error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>

namespace parz::analysis {
namespace {

using sched::Rect;

/// Summed-area table of a row-major w x h grid: (w+1) x (h+1), zero first row and column.
std::vector<double> make_sat(const std::vector<double>& v, int w, int h) {
  std::vector<double> s(static_cast<std::size_t>(w + 1) * static_cast<std::size_t>(h + 1), 0.0);
  for (int y = 0; y < h; ++y) {
    double row = 0;
    for (int x = 0; x < w; ++x) {
      row += v[static_cast<std::size_t>(y) * w + x];
      s[static_cast<std::size_t>(y + 1) * (w + 1) + x + 1] = s[static_cast<std::size_t>(y) * (w + 1) + x + 1] + row;
    }
  }
  return s;
}

/// Integral over [x0, x1) x [y0, y1) in grid units of the piecewise-constant grid behind `s`
/// (fractional bounds: the table interpolated bilinearly, exact for constant cells).
double sat_integral(const std::vector<double>& s, int w, int h, double x0, double y0, double x1, double y1) {
  x0 = std::clamp(x0, 0.0, double(w));
  x1 = std::clamp(x1, 0.0, double(w));
  y0 = std::clamp(y0, 0.0, double(h));
  y1 = std::clamp(y1, 0.0, double(h));
  if (x1 <= x0 || y1 <= y0) return 0;
  auto at = [&](double x, double y) {
    const int ix = std::min(static_cast<int>(x), w - 1), iy = std::min(static_cast<int>(y), h - 1);
    const double fx = x - ix, fy = y - iy;
    auto S = [&](int a, int b) { return s[static_cast<std::size_t>(b) * (w + 1) + a]; };
    return (1 - fx) * (1 - fy) * S(ix, iy) + fx * (1 - fy) * S(ix + 1, iy) + (1 - fx) * fy * S(ix, iy + 1) +
           fx * fy * S(ix + 1, iy + 1);
  };
  return at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
}

/// sat_integral() at whole grid units: four look-ups. The bilinear weights there are 0 and 1
/// (the top edge takes the table's last column or row with weight 1), so the values are
/// sat_integral()'s to the bit; a policy's per-frame estimates of its tiles go through here.
double sat_integral(const std::vector<double>& s, int w, int h, int x0, int y0, int x1, int y1) {
  x0 = std::clamp(x0, 0, w);
  x1 = std::clamp(x1, 0, w);
  y0 = std::clamp(y0, 0, h);
  y1 = std::clamp(y1, 0, h);
  if (x1 <= x0 || y1 <= y0) return 0;
  auto S = [&](int a, int b) { return s[static_cast<std::size_t>(b) * (w + 1) + a]; };
  return S(x1, y1) - S(x0, y1) - S(x1, y0) + S(x0, y0);
}

/// Least squares with non-negative coefficients (active set: drop the most negative, refit).
std::vector<double> nnls(const std::vector<std::vector<double>>& X, const std::vector<double>& y) {
  const std::size_t k = X.empty() ? 0 : X[0].size();
  std::vector<bool> on(k, true);
  for (std::size_t j = 0; j < k; ++j) {
    bool any = false;
    for (const auto& row : X) any = any || row[j] != 0;
    on[j] = any;
  }
  std::vector<double> beta(k, 0.0);
  for (std::size_t iter = 0; iter <= k; ++iter) {
    std::vector<std::size_t> idx;
    for (std::size_t j = 0; j < k; ++j)
      if (on[j]) idx.push_back(j);
    const std::size_t m = idx.size();
    std::fill(beta.begin(), beta.end(), 0.0);
    if (m == 0) return beta;
    // normal equations, columns scaled to unit norm for conditioning
    std::vector<double> scale(m, 0.0);
    for (std::size_t a = 0; a < m; ++a) {
      for (const auto& row : X) scale[a] += row[idx[a]] * row[idx[a]];
      scale[a] = scale[a] > 0 ? 1.0 / std::sqrt(scale[a]) : 1.0;
    }
    std::vector<std::vector<double>> A(m, std::vector<double>(m + 1, 0.0));
    for (std::size_t r = 0; r < X.size(); ++r)
      for (std::size_t a = 0; a < m; ++a) {
        const double xa = X[r][idx[a]] * scale[a];
        for (std::size_t b = 0; b < m; ++b) A[a][b] += xa * X[r][idx[b]] * scale[b];
        A[a][m] += xa * y[r];
      }
    for (std::size_t a = 0; a < m; ++a) A[a][a] += 1e-12;  // ridge against exact collinearity
    for (std::size_t c = 0; c < m; ++c) {                  // Gaussian elimination, partial pivoting
      std::size_t piv = c;
      for (std::size_t r = c + 1; r < m; ++r)
        if (std::abs(A[r][c]) > std::abs(A[piv][c])) piv = r;
      std::swap(A[c], A[piv]);
      if (std::abs(A[c][c]) < 1e-300) continue;
      for (std::size_t r = 0; r < m; ++r) {
        if (r == c) continue;
        const double f = A[r][c] / A[c][c];
        for (std::size_t q = c; q <= m; ++q) A[r][q] -= f * A[c][q];
      }
    }
    std::size_t worst = m;
    double worst_v = 0;
    for (std::size_t a = 0; a < m; ++a) {
      const double v = std::abs(A[a][a]) < 1e-300 ? 0.0 : A[a][m] / A[a][a] * scale[a];
      beta[idx[a]] = v;
      if (v < worst_v) worst_v = v, worst = a;
    }
    if (worst == m) return beta;
    on[idx[worst]] = false;
  }
  return beta;
}

}  // namespace

const char* model_name(ModelKind kind) {
  switch (kind) {
    case ModelKind::density: return "density";
    case ModelKind::additive: return "additive";
    case ModelKind::hybrid: return "hybrid";
  }
  return "?";
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}

/// The median time of a calibration grid's rects without a point (0 when it has none).
static double median_empty(const Calibration& cal) {
  std::vector<double> empties;
  for (std::size_t i = 0; i < cal.time_s.size(); ++i)
    if (cal.counters[i].points == 0) empties.push_back(cal.time_s[i]);
  return quantile(empties, 0.5);
}

static FitError fit_error(const std::vector<double>& y, const std::vector<double>& pred) {
  FitError f;
  std::vector<double> rel;
  double mean = 0, ss_tot = 0, ss_res = 0;
  for (double v : y) mean += v / double(y.size());
  for (std::size_t i = 0; i < y.size(); ++i) {
    ss_res += (y[i] - pred[i]) * (y[i] - pred[i]);
    ss_tot += (y[i] - mean) * (y[i] - mean);
    if (y[i] > 0) rel.push_back(std::abs(pred[i] - y[i]) / y[i]);
  }
  f.samples = y.size();
  f.median_rel = quantile(rel, 0.5);
  f.p90_rel = quantile(rel, 0.9);
  f.max_rel = rel.empty() ? 0 : *std::max_element(rel.begin(), rel.end());
  f.r2 = ss_tot > 0 ? 1 - ss_res / ss_tot : 1;
  return f;
}

std::vector<Rect> Profile::grid(int size) const {
  return sched::make_tiles(width, height, sched::TileSpec::by_size(size, size));
}

std::vector<Rect> Profile::blocks(const Rect& r) const {
  if (r.empty()) return {};
  if (block <= 0) return {r};
  const int nx = (r.width() + block - 1) / block, ny = (r.height() + block - 1) / block;
  std::vector<Rect> out;
  out.reserve(static_cast<std::size_t>(nx) * ny);
  for (int by = 0; by < ny; ++by)
    for (int bx = 0; bx < nx; ++bx)
      out.push_back({r.x0 + static_cast<int>(std::int64_t{r.width()} * bx / nx),
                     r.y0 + static_cast<int>(std::int64_t{r.height()} * by / ny),
                     r.x0 + static_cast<int>(std::int64_t{r.width()} * (bx + 1) / nx),
                     r.y0 + static_cast<int>(std::int64_t{r.height()} * (by + 1) / ny)});
  return out;
}

double Profile::sum_density(double x0, double y0, double x1, double y1) const {
  if (sat_density_.empty()) return 0;
  return sat_integral(sat_density_, width, height, x0, y0, x1, y1);
}

double Profile::sum_cells(const std::vector<double>& sat, const Rect& r) const {
  // pixel -> fractional cell coordinate (the last cell may be narrower)
  auto to_cell = [&](int x, int n, int extent) {
    const int c = std::min(x / cell_, n - 1);
    const int w = std::min(cell_, extent - c * cell_);
    return c + double(x - c * cell_) / w;
  };
  return sat_integral(sat, cols_, rows_, to_cell(r.x0, cols_, width), to_cell(r.y0, rows_, height),
                      to_cell(r.x1, cols_, width), to_cell(r.y1, rows_, height));
}

double Profile::points_of_block(const Rect& b) const {
  return sum_density(b.x0 - margin, b.y0 - margin, b.x1 + margin, b.y1 + margin);
}

double Profile::excess_of(const Rect& b) const {
  // The table's four-corner difference leaves rounding of about 1e-16 of its running sums where
  // the cells hold no excess; a fit on such a column would give it an absurd coefficient (fuel:
  // 2e12 seconds per second on the finest grid, whose rects with points have none), so what is
  // below a billionth of the frame's total excess is none.
  const double e = sum_cells(sat_excess_, b);
  return e > 1e-9 * sat_excess_.back() ? e : 0.0;
}

double Profile::empty_base_s(const Rect& b) const {
  return empty_call + empty_per_pixel * double(b.area()) + empty_per_row * double(b.height());
}

double Profile::block_s(const Rect& b) const {
  const double pts = points_of_block(b);
  if (models.empty()) return 0;
  // coefficients interpolated in log2 of the block's side (geometric mean of its sides)
  const double side = std::log2(std::sqrt(double(b.area())));
  std::size_t hi = 0;
  while (hi < models.size() && std::log2(double(models[hi].size)) < side) ++hi;
  const SizeModel* a = &models[hi == 0 ? 0 : hi - 1];
  const SizeModel* c = &models[std::min(hi, models.size() - 1)];
  double f = 0;
  if (a != c) f = (side - std::log2(double(a->size))) / (std::log2(double(c->size)) - std::log2(double(a->size)));
  auto mix = [&](double SizeModel::*m) { return (1 - f) * a->*m + f * c->*m; };
  if (pts < 0.5) return empty_base_s(b) + mix(&SizeModel::empty_excess) * excess_of(b);
  return mix(&SizeModel::per_call) + mix(&SizeModel::per_point) * pts +
         mix(&SizeModel::per_fragment) * sum_cells(sat_frag_, b) +
         mix(&SizeModel::per_segment) * sum_cells(sat_seg_, b) + mix(&SizeModel::per_excess) * excess_of(b);
}

void Profile::build_tables() {
  const Calibration& fine = calibration.front();
  cell_ = fine.size;
  cols_ = (width + cell_ - 1) / cell_;
  rows_ = (height + cell_ - 1) / cell_;
  std::vector<double> frag(fine.counters.size()), seg(frag.size()), et(frag.size()), excess(frag.size());
  const double fine_empty = median_empty(fine);
  double sum_faces = 0, sum_points = 0;
  for (std::size_t i = 0; i < fine.counters.size(); ++i) {
    frag[i] = double(fine.counters[i].fragments);
    seg[i] = double(fine.counters[i].segments);
    et[i] = double(fine.counters[i].early_terminated);
    excess[i] = fine.counters[i].points == 0 ? std::max(0.0, fine.time_s[i] - fine_empty) : 0.0;
    sum_faces += double(fine.counters[i].faces);
    sum_points += double(fine.counters[i].points);
  }
  faces_per_point_ = sum_points > 0 ? sum_faces / sum_points : 0;
  sat_frag_ = make_sat(frag, cols_, rows_);
  sat_seg_ = make_sat(seg, cols_, rows_);
  sat_et_ = make_sat(et, cols_, rows_);
  sat_time_ = make_sat(fine.time_s, cols_, rows_);
  sat_excess_ = make_sat(excess, cols_, rows_);
  sat_cells_ = make_sat(std::vector<double>(fine.time_s.size(), 1.0), cols_, rows_);
  sat_density_ = density.empty() ? std::vector<double>{} : make_sat(density, width, height);
}

void Profile::fit_cell_call() {
  // A rect of the coarser grids swept in nb blocks covering K fine cells (fractional at the
  // ragged edges) costs T = S - a (K - nb), S the cells' measured times under it: a call is in
  // every cell's time and in every block's once. Each rect implies a = (S - T) / (K - nb); a
  // is their median, kept in [0, the cheapest cell's time] so that no cell's share goes below
  // nothing. The median, not least squares: the implied values have heavy tails both ways (the
  // Mandelbrot: p10 20 ns, median 450 ns, p90 30 us, the costly rects' noise), and a fit on
  // relative error moved 27-180 ns between two profiles of one renderer.
  cell_call_s = 0;
  double cheapest = std::numeric_limits<double>::infinity();
  for (double t : calibration.front().time_s)
    if (t > 0) cheapest = std::min(cheapest, t);
  if (calibration.size() < 2 || !std::isfinite(cheapest)) return;
  std::vector<double> implied;
  for (std::size_t g = 1; g < calibration.size(); ++g) {
    const auto rects = grid(calibration[g].size);
    for (std::size_t i = 0; i < rects.size(); ++i) {
      const double T = calibration[g].time_s[i];
      if (!(T > 0)) continue;
      double S = 0, K = 0;
      int nb = 0;
      for (const auto& b : blocks(rects[i])) S += sum_cells(sat_time_, b), K += sum_cells(sat_cells_, b), ++nb;
      if (K - nb >= 0.5) implied.push_back((S - T) / (K - nb));
    }
  }
  if (!implied.empty()) cell_call_s = std::clamp(quantile(implied, 0.5), 0.0, cheapest);
}

void Profile::build_share_tables() {
  sat_hybrid_.clear();
  sat_rows_.clear();
  const Calibration& fine = calibration.front();
  if (!row_time_s.empty()) {  // each cell's time less a call, down its rows by their times, across by area
    std::vector<double> w(static_cast<std::size_t>(width) * height, 0.0);
    for (int cy = 0; cy < rows_; ++cy)
      for (int cx = 0; cx < cols_; ++cx) {
        const int x0 = cx * cell_, y0 = cy * cell_, x1 = std::min(width, x0 + cell_), y1 = std::min(height, y0 + cell_);
        const double t = std::max(0.0, fine.time_s[static_cast<std::size_t>(cy) * cols_ + cx] - cell_call_s);
        auto row = [&](int y) {
          return std::max(0.0, row_time_s[static_cast<std::size_t>(y) * cols_ + cx] - cell_call_s);
        };
        double sum = 0;
        for (int y = y0; y < y1; ++y) sum += row(y);
        for (int y = y0; y < y1; ++y) {
          const double share = sum > 0 ? row(y) / sum : 1.0 / (y1 - y0);
          for (int x = x0; x < x1; ++x) w[static_cast<std::size_t>(y) * width + x] = t * share / (x1 - x0);
        }
      }
    sat_rows_ = make_sat(w, width, height);
  }
  if (density.empty()) return;
  std::vector<double> w(static_cast<std::size_t>(width) * height, 0.0);
  for (int cy = 0; cy < rows_; ++cy)
    for (int cx = 0; cx < cols_; ++cx) {
      const int x0 = cx * cell_, y0 = cy * cell_, x1 = std::min(width, x0 + cell_), y1 = std::min(height, y0 + cell_);
      double mass = 0;
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) mass += density[static_cast<std::size_t>(y) * width + x];
      const double t = std::max(0.0, fine.time_s[static_cast<std::size_t>(cy) * cols_ + cx] - cell_call_s);
      const double area = double(x1 - x0) * (y1 - y0);
      for (int y = y0; y < y1; ++y)
        for (int x = x0; x < x1; ++x) {
          const std::size_t i = static_cast<std::size_t>(y) * width + x;
          w[i] = mass > 0 ? t * density[i] / mass : t / area;
        }
    }
  sat_hybrid_ = make_sat(w, width, height);
}

double Profile::cell_block_s(const Rect& b) const {
  const double shares = kind == ModelKind::hybrid && !sat_hybrid_.empty()
                            ? sat_integral(sat_hybrid_, width, height, b.x0, b.y0, b.x1, b.y1)
                        : !sat_rows_.empty() ? sat_integral(sat_rows_, width, height, b.x0, b.y0, b.x1, b.y1)
                                             : sum_cells(sat_time_, b) - cell_call_s * sum_cells(sat_cells_, b);
  return cell_call_s + std::max(0.0, shares);
}

CandidateError Profile::probe_error(ModelKind k) const {
  CandidateError c;
  c.kind = k;
  c.margin = margin;
  std::map<int, std::vector<double>> rel;  // band rows (0: whole) -> relative errors
  for (const auto& pr : probes) {
    if (!(pr.time_s > 0) || pr.task.empty()) continue;
    double pred = 0;
    if (pr.band_rows > 0)
      for (int y = pr.task.y0; y < pr.task.y1; y += pr.band_rows)
        pred += predict_band_s(pr.task, y, std::min(y + pr.band_rows, pr.task.y1));
    else pred = predict_s(pr.task);
    rel[pr.band_rows].push_back(std::abs(pred - pr.time_s) / pr.time_s);
  }
  for (const auto& [rows, e] : rel) {
    CandidateError::Group g;
    g.name = rows == 0 ? "whole tiles" : "bands of " + std::to_string(rows) + (rows == 1 ? " row" : " rows");
    g.tasks = e.size();
    g.median_rel = quantile(e, 0.5);
    g.p90_rel = quantile(e, 0.9);
    c.score = std::max({c.score, g.median_rel / kValidationMedianLimit, g.p90_rel / kValidationP90Limit});
    c.groups.push_back(std::move(g));
  }
  return c;
}

void Profile::choose_model() {
  candidates.clear();
  bool counts_points = false;
  for (const auto& cal : calibration)
    for (const auto& k : cal.counters) counts_points = counts_points || k.points > 0;
  const bool density_ok = !density.empty() && counts_points;
  if (probes.empty()) {  // nothing held out: the form the renderer's shape suggests
    kind = density_ok ? ModelKind::density : ModelKind::additive;
    return;
  }
  // the candidates in order of what they assume; a later one must beat the earlier by 2% of
  // the score to be chosen (near a tie, the one that assumes less)
  kind = ModelKind::additive;
  candidates.push_back(probe_error(kind));
  if (!density.empty()) {
    kind = ModelKind::hybrid;
    candidates.push_back(probe_error(kind));
  }
  if (density_ok) {
    // the margin at or below the counted one whose probes are priced best
    const double counted = margin;
    kind = ModelKind::density;
    CandidateError best;
    double best_m = 0;
    for (int step = 0;; ++step) {
      const double m = std::min(counted, 0.25 * step);
      margin = m;
      auto c = probe_error(kind);
      if (step == 0 || c.score < best.score) best = std::move(c), best_m = m;
      if (m >= counted) break;
    }
    margin = best_m;
    candidates.push_back(std::move(best));
  }
  std::size_t pick = 0;
  for (std::size_t i = 1; i < candidates.size(); ++i)
    if (candidates[i].score < 0.98 * candidates[pick].score) pick = i;
  kind = candidates[pick].kind;
  if (kind != ModelKind::density && density_ok) margin = candidates.back().margin;  // for predict_counters
}

const CandidateError* Profile::chosen() const {
  for (const auto& c : candidates)
    if (c.kind == kind) return &c;
  return nullptr;
}

std::string Profile::model_warning() const {
  std::string out;
  if (const auto* c = chosen(); c && c->score > 1) {
    out = std::string("the cost model (") + model_name(kind) +
          ", the best of the candidates) misses its goal (median <= 10%, p90 <= 25%) on the profile's held-out probes:";
    for (const auto& g : c->groups) {
      char b[128];
      std::snprintf(b, sizeof b, " %s median %.1f%%, p90 %.1f%%;", g.name.c_str(), 100 * g.median_rel, 100 * g.p90_rel);
      out += b;
    }
    out.back() = '.';
  }
  if (!held_out.warning.empty())
    out += (out.empty() ? "profile --validate: " : " profile --validate: ") + held_out.warning;
  return out;
}

void Profile::fit_model() {
  if (width < 1 || height < 1) throw InputError("profile: empty image");
  if (calibration.empty()) throw InputError("profile: no calibration grid");
  for (std::size_t g = 0; g < calibration.size(); ++g) {
    const auto& cal = calibration[g];
    if (cal.size < 1 || (g > 0 && cal.size <= calibration[g - 1].size))
      throw InputError("profile: calibration sizes must be >= 1 and increasing");
    const std::size_t n = grid(cal.size).size();
    if (cal.time_s.size() != n || cal.counters.size() != n)
      throw InputError("profile: calibration grid " + std::to_string(cal.size) + " must hold " + std::to_string(n) +
                       " rects, has " + std::to_string(cal.time_s.size()));
  }
  if (!density.empty() && density.size() != static_cast<std::size_t>(width) * height)
    throw InputError("profile: density must hold width*height values");
  if (!row_time_s.empty() &&
      row_time_s.size() !=
          static_cast<std::size_t>((width + calibration.front().size - 1) / calibration.front().size) * height)
    throw InputError("profile: row_time_s must hold (the finest grid's columns) x height values");
  build_tables();
  // margin: the growth that best predicts every calibration rect's measured points (bounded
  // by the probes in choose_model)
  margin = 0;
  if (!density.empty()) {
    double best = 0, best_err = -1;
    for (double m = 0; m <= 8.0; m += 0.05) {
      margin = m;
      double e = 0;
      for (const auto& cal : calibration) {
        const auto rects = grid(cal.size);
        for (std::size_t i = 0; i < rects.size(); ++i) {
          double pts = 0;
          for (const auto& b : blocks(rects[i])) pts += points_of_block(b);
          const double d = pts - double(cal.counters[i].points);
          e += d * d;
        }
      }
      if (best_err < 0 || e < best_err) best_err = e, best = m;
    }
    margin = best;
  }
  // one linear model per grid, on its rects with points (counters as measured)
  models.clear();
  for (const auto& cal : calibration) {
    const auto rects = grid(cal.size);
    std::vector<std::vector<double>> X;
    std::vector<double> y;
    for (std::size_t i = 0; i < rects.size(); ++i) {
      const auto& k = cal.counters[i];
      if (k.points == 0) continue;
      X.push_back({1.0, double(k.points), double(k.fragments), double(k.segments), excess_of(rects[i])});
      y.push_back(cal.time_s[i]);
    }
    SizeModel m;
    m.size = cal.size;
    if (!y.empty()) {
      // Weighted least squares, each row by 1/sqrt(its time): a rect's timing noise grows with
      // its time (variance about proportional to it), so a plain fit let the largest rects set
      // the per-call cost, which their totals cannot resolve, and priced the blocks with few
      // points at the data's edge 1.5-4x over (cthead, 56-px grid: per_call 43-77 us where a
      // block with 17 points costs 17 us). A fit on relative error (weights 1/time) gave the
      // small rects the say instead and met fewer rows (docs/simulator.md).
      std::vector<std::vector<double>> Xw = X;
      std::vector<double> yw = y;
      for (std::size_t r = 0; r < y.size(); ++r) {
        const double w = 1.0 / std::sqrt(std::max(y[r], 1e-12));
        for (double& v : Xw[r]) v *= w;
        yw[r] *= w;
      }
      const auto beta = nnls(Xw, yw);
      m.per_call = beta[0], m.per_point = beta[1], m.per_fragment = beta[2], m.per_segment = beta[3],
      m.per_excess = beta[4];
      std::vector<double> pred;
      for (const auto& row : X) {
        double p = 0;
        for (std::size_t j = 0; j < beta.size(); ++j) p += beta[j] * row[j];
        pred.push_back(p);
      }
      m.fit = fit_error(y, pred);
    }
    m.empty = median_empty(cal);
    models.push_back(m);
  }
  fit_empty_model();
  fit_cell_call();
  build_share_tables();
  choose_model();
  // the whole model (predicted counters, interpolation, empty blocks) on every calibration rect
  std::vector<double> y, pred;
  for (const auto& cal : calibration) {
    const auto rects = grid(cal.size);
    for (std::size_t i = 0; i < rects.size(); ++i) {
      y.push_back(cal.time_s[i]);
      pred.push_back(predict_s(rects[i]));
    }
  }
  fit = fit_error(y, pred);
}

void Profile::fit_empty_model() {
  // Every calibration rect without a point, each row divided by its time: least squares on
  // relative error, so that the 0.1 us cells of the finest grid and the 5 us rects of the
  // coarsest weigh alike. Columns: 1, pixels, rows, then excess(b) in its grid's own column
  // (the grids' ragged last rows and columns give rects of other shapes, so that pixels and
  // rows are told apart).
  std::vector<std::vector<double>> X;
  std::vector<double> y, t;
  for (std::size_t g = 0; g < calibration.size(); ++g) {
    const auto rects = grid(calibration[g].size);
    for (std::size_t i = 0; i < rects.size(); ++i) {
      const double s = calibration[g].time_s[i];
      if (calibration[g].counters[i].points != 0 || !(s > 0)) continue;
      std::vector<double> row(3 + calibration.size(), 0.0);
      row[0] = 1 / s;
      row[1] = double(rects[i].area()) / s;
      row[2] = double(rects[i].height()) / s;
      row[3 + g] = excess_of(rects[i]) / s;
      X.push_back(std::move(row));
      y.push_back(1.0);
      t.push_back(s);
    }
  }
  empty_call = empty_per_pixel = empty_per_row = 0;
  for (auto& m : models) m.empty_excess = 0;
  empty_fit = {};
  if (y.size() < 3 + calibration.size()) {  // too few to fit: each size's median, per pixel
    double px = 0, s = 0;
    for (std::size_t g = 0; g < models.size(); ++g)
      if (models[g].empty > 0) px += double(calibration[g].size) * calibration[g].size, s += models[g].empty;
    empty_per_pixel = px > 0 ? s / px : 0;
    return;
  }
  const auto beta = nnls(X, y);
  empty_call = beta[0];
  empty_per_pixel = beta[1];
  empty_per_row = beta[2];
  for (std::size_t g = 0; g < models.size(); ++g) models[g].empty_excess = beta[3 + g];
  std::vector<double> pred;
  for (std::size_t r = 0; r < X.size(); ++r) {
    double p = 0;
    for (std::size_t j = 0; j < beta.size(); ++j) p += beta[j] * X[r][j];
    pred.push_back(p * t[r]);
  }
  empty_fit = fit_error(t, pred);
}

sched::Counters Profile::predict_counters(const Rect& rect) const {
  sched::Counters k;
  if (rect.empty()) return k;
  double pts = 0;
  for (const auto& b : blocks(rect)) pts += points_of_block(b);
  k.points = static_cast<std::uint64_t>(std::llround(pts));
  k.faces = static_cast<std::uint64_t>(std::llround(pts * faces_per_point_));
  k.fragments = static_cast<std::uint64_t>(std::llround(sum_cells(sat_frag_, rect)));
  k.segments = static_cast<std::uint64_t>(std::llround(sum_cells(sat_seg_, rect)));
  k.early_terminated = static_cast<std::uint64_t>(std::llround(sum_cells(sat_et_, rect)));
  return k;
}

double Profile::band_rows_repeated(int rows) const {
  const auto& r = band_repeats;
  if (r.empty() || rows < 1) return 0;
  if (rows <= r.front().rows) return r.front().rows_repeated;
  if (rows >= r.back().rows) return r.back().rows_repeated;
  std::size_t hi = 1;
  while (r[hi].rows < rows) ++hi;
  const double f = std::log2(double(rows) / r[hi - 1].rows) / std::log2(double(r[hi].rows) / r[hi - 1].rows);
  return (1 - f) * r[hi - 1].rows_repeated + f * r[hi].rows_repeated;
}

double Profile::predict_band_s(const Rect& task, int y0, int y1) const {
  if (y1 <= y0) return 0;
  if (!shared_bands) return predict_s(task.rows(y0, y1));
  // what the band adds; the prefix's price is not monotone everywhere (its blocks change as
  // it grows), so a band never costs less than nothing
  if (y0 <= task.y0) return predict_s(task.rows(task.y0, y1));
  // the repeat is of face-level work: a row's worth of the task less what its pixels cost
  // empty (a task without a point repeats nothing; band_call_s is what its bands cost)
  const double per_row = band_rows_repeated(y1 - y0);
  double repeated = 0;
  if (per_row > 0) {
    double empty = 0;
    for (const auto& b : blocks(task)) empty += empty_base_s(b);
    repeated = per_row * std::max(0.0, predict_s(task) - empty) / task.height();
  }
  return std::max(0.0, predict_s(task.rows(task.y0, y1)) - predict_s(task.rows(task.y0, y0))) + band_call_s + repeated;
}

sched::Counters Profile::predict_band_counters(const Rect& task, int y0, int y1) const {
  const Rect band = task.rows(y0, y1);
  if (!shared_bands || y0 <= task.y0) return predict_counters(band);
  // points and faces: those the band's rows add to the shaft; the rest is additive per pixel
  sched::Counters k = predict_counters(band);
  const sched::Counters upto = predict_counters(task.rows(task.y0, y1)),
                        before = predict_counters(task.rows(task.y0, y0));
  k.points = upto.points > before.points ? upto.points - before.points : 0;
  k.faces = upto.faces > before.faces ? upto.faces - before.faces : 0;
  return k;
}

double Profile::predict_s(const Rect& rect) const {
  double t = 0;
  if (kind == ModelKind::density)
    for (const auto& b : blocks(rect)) t += block_s(b);
  else
    for (const auto& b : blocks(rect)) t += cell_block_s(b);
  return t;
}

std::vector<double> Profile::estimate_points(std::span<const Rect> rects) const {
  std::vector<double> out;
  out.reserve(rects.size());
  for (const auto& r : rects)
    out.push_back(
        r.empty() || sat_density_.empty() ? 0.0 : sat_integral(sat_density_, width, height, r.x0, r.y0, r.x1, r.y1));
  return out;
}

}  // namespace parz::analysis
