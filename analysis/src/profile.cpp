// Measuring profiles, validating them, and their JSON form.
#include "parz/analysis/profile.hpp"

#include "parz/base/error.hpp"
#include "parz/scheduling/executor.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>

namespace parz::analysis {
namespace {

using sched::Rect;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double time_render(sched::TileRenderer& r, const Rect& rect, sched::Counters* counters) {
  const auto t0 = Clock::now();
  const sched::Counters c = r.render(rect);
  const double s = seconds_since(t0);
  if (counters) *counters = c;
  return s;
}

/// The order a pass renders `rects` in (row-major tiles): odd passes go right to left along
/// each row (each run of rects with the same top edge). A rect's time depends on the rect
/// rendered before it: one right after its left neighbour finds much of its output on the
/// way to the cache, one after a jump (the first of each row of tiles) does not, and pays up
/// to twice an empty tile's time for it in some processes and not in others (the state of the
/// caches, docs/simulator.md "The tile after a jump"). That is the frame's history, not the
/// rect's cost; with the fastest of the two directions every rect is timed at least once right
/// after a neighbour on its row, and its two times still lie a whole pass apart (a pass run
/// backwards from the end would time the last rows twice in a row, in one noisy moment).
std::vector<std::size_t> pass_order(int pass, const std::vector<Rect>& rects) {
  std::vector<std::size_t> order(rects.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  if (pass % 2 == 0) return order;
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j < order.size() && rects[j].y0 == rects[i].y0) ++j;
    std::reverse(order.begin() + static_cast<std::ptrdiff_t>(i), order.begin() + static_cast<std::ptrdiff_t>(j));
    i = j;
  }
  return order;
}

/// best < 0 (none yet) or the fastest time so far; keeps the faster of it and s.
void keep_fastest(double& best, double s) { best = best < 0 ? s : std::min(best, s); }

/// Hands out a rect's rows `rows` at a time (what a banded policy does to a task).
class FixedBands final : public sched::BandSource {
 public:
  FixedBands(const Rect& r, int rows) : r_(r), rows_(std::max(rows, 1)), y_(r.y0) {}
  std::optional<Rect> next_band() override {
    if (y_ >= r_.y1) return std::nullopt;
    const Rect b = r_.rows(y_, std::min(y_ + rows_, r_.y1));
    y_ = b.y1;
    return b;
  }

 private:
  Rect r_;
  int rows_, y_;
};

/// Seconds to render `rect` through render_bands in bands of `rows` rows.
double time_bands(sched::TileRenderer& r, const Rect& rect, int rows) {
  FixedBands bands(rect, rows);
  const auto t0 = Clock::now();
  r.render_bands(rect, bands);
  return seconds_since(t0);
}

/// Seconds to render `rect`'s bands of `rows` rows as rects of their own.
double time_separate_bands(sched::TileRenderer& r, const Rect& rect, int rows) {
  double s = 0;
  for (int y = rect.y0; y < rect.y1; y += rows) s += time_render(r, rect.rows(y, std::min(y + rows, rect.y1)), nullptr);
  return s;
}

class NullRenderer final : public sched::TileRenderer {
 public:
  sched::Counters render(const Rect&) override { return {}; }
};

/// Runs the tiles in order on every worker's turn, through run_task (what every policy pays).
class InOrder final : public sched::Policy {
 public:
  std::string name() const override { return "in-order"; }
  void run(sched::FrameContext& ctx) override {
    ctx.run_workers([&](int w) {
      for (const auto& t : ctx.tiles()) ctx.run_task(w, t);
    });
  }
};

/// The probes' tile side: the geometric mean of the two largest calibration sizes (24 and 56:
/// 37 px), at most a third of the image's shorter side (a small image still gets 9 probe
/// tiles or more), moved off every calibration size and off the cells' grid.
int probe_side(const std::vector<int>& sizes, int width, int height) {
  const double a = sizes.size() > 1 ? sizes[sizes.size() - 2] : sizes.back(), b = sizes.back();
  int s = static_cast<int>(std::lround(sizes.size() > 1 ? std::sqrt(a * b) : 1.5 * b));
  s = std::max(2, std::min(s, std::min(width, height) / 3));
  while (std::find(sizes.begin(), sizes.end(), s) != sizes.end() || s % sizes.front() == 0) ++s;
  return s;
}

/// Held-out probes (Profile::probes): every tile of a grid of another size, whole, and 16 of
/// them (the 8 costliest and 8 spread over the rest by cost) in bands of 1 and 4 rows through
/// render_bands. Each keeps its fastest of o.repeat passes, in the calibration's order.
void measure_probes(sched::TileRenderer& renderer, Profile& p, const ProfileOptions& o) {
  const int side = o.probe_size > 0 ? o.probe_size : probe_side(o.sizes, p.width, p.height);
  const auto rects = sched::make_tiles(p.width, p.height, sched::TileSpec::by_size(side, side));
  std::vector<double> whole(rects.size(), -1.0);
  for (int pass = 0; pass < o.repeat; ++pass)
    for (const std::size_t i : pass_order(pass, rects))
      keep_fastest(whole[i], time_render(renderer, rects[i], nullptr));
  std::vector<std::size_t> order(rects.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return whole[a] > whole[b]; });
  std::vector<std::size_t> picked;
  for (std::size_t k = 0; k < std::min<std::size_t>(8, order.size()); ++k) picked.push_back(order[k]);
  if (order.size() > 8)
    for (std::size_t k = 0; k < 8; ++k) {
      const std::size_t i = order[8 + k * (order.size() - 8) / 8];
      if (std::find(picked.begin(), picked.end(), i) == picked.end()) picked.push_back(i);
    }
  p.probes.clear();
  for (std::size_t i = 0; i < rects.size(); ++i) p.probes.push_back({rects[i], 0, whole[i]});
  for (const int rows : {1, 4})
    for (const std::size_t i : picked) {
      double best = -1;
      for (int pass = 0; pass < o.repeat; ++pass) keep_fastest(best, time_bands(renderer, rects[i], rows));
      p.probes.push_back({rects[i], rows, best});
    }
}

}  // namespace

double measure_task_overhead(int tasks) {
  std::vector<Rect> tiles(static_cast<std::size_t>(std::max(tasks, 1)), Rect{0, 0, 1, 1});
  sched::Executor ex(1);
  NullRenderer r;
  InOrder policy;
  double best = -1;
  for (int pass = 0; pass < 3; ++pass) {
    const auto trace = ex.run(policy, r, tiles);
    const double per = (trace.work_end_s - trace.work_begin_s) / double(tiles.size());
    if (best < 0 || per < best) best = per;
  }
  return best;
}

Profile measure_profile(sched::TileRenderer& renderer, int width, int height, const ProfileOptions& o) {
  if (width < 1 || height < 1) throw UsageError("profile: the image is empty");
  if (o.sizes.empty() || o.repeat < 1) throw UsageError("profile: give at least one cell size and repeat >= 1");
  const auto t0 = Clock::now();
  Profile p;
  p.width = width;
  p.height = height;
  p.block = o.block;
  const int total = static_cast<int>(o.sizes.size()) * o.repeat;
  int done = 0;
  for (int size : o.sizes) {
    Calibration cal;
    cal.size = size;
    const auto rects = p.grid(size);
    cal.time_s.assign(rects.size(), 0.0);
    cal.counters.resize(rects.size());
    for (int pass = 0; pass < o.repeat; ++pass) {
      for (const std::size_t i : pass_order(pass, rects)) {
        sched::Counters k;
        const double s = time_render(renderer, rects[i], &k);
        if (pass == 0 || s < cal.time_s[i]) cal.time_s[i] = s;
        cal.counters[i] = k;
      }
      if (o.progress) o.progress(++done, total);
    }
    p.calibration.push_back(std::move(cal));
  }
  // the renderer's point density: its estimate for every single pixel
  std::vector<Rect> pixels;
  pixels.reserve(static_cast<std::size_t>(width) * height);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) pixels.push_back({x, y, x + 1, y + 1});
  p.density = renderer.estimate_costs(pixels);
  PARZ_CHECK(p.density.empty() || p.density.size() == pixels.size(),
             "TileRenderer::estimate_costs returned the wrong number of estimates");
  bool any = false;
  for (double d : p.density) any = any || d != 0;
  if (!any) p.density.clear();
  // No estimates to share a cell's time inside it: the finest cells' rows, each alone. A
  // banded policy's thin bands cut cells across their rows, and a renderer's cost can vary
  // 100-fold down one cell (the Mandelbrot's edge of the set: 8-px cells shared by area priced
  // 1-row bands 34% off at the median, docs/simulator.md).
  if (p.density.empty()) {
    const int cell = o.sizes.front(), cols = (width + cell - 1) / cell;
    std::vector<Rect> rows;
    rows.reserve(static_cast<std::size_t>(cols) * height);
    for (int y = 0; y < height; ++y)
      for (int cx = 0; cx < cols; ++cx) rows.push_back({cx * cell, y, std::min(width, cx * cell + cell), y + 1});
    p.row_time_s.assign(rows.size(), -1.0);
    for (int pass = 0; pass < o.repeat; ++pass)
      for (const std::size_t i : pass_order(pass, rows))
        keep_fastest(p.row_time_s[i], time_render(renderer, rows[i], nullptr));
  }
  // Do the renderer's bands share their task's set-up? Its costliest tiles of the largest grid
  // in 4-row bands through render_bands, against the same tiles whole and as band rects of
  // their own: whichever the banded time is closer to decides (Profile::shared_bands). The
  // same tiles in bands of 1 and 16 rows give what a band repeats at other heights.
  {
    const Calibration& mid = p.calibration.back();  // the largest tiles: tasks as policies see them
    const auto rects = p.grid(mid.size);
    std::vector<std::size_t> order(rects.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return mid.time_s[a] > mid.time_s[b]; });
    // a band's own cost: the 16 cheapest tiles (most hold nothing) in 1-row bands, against whole
    {
      double whole = 0, banded = 0;
      int extra_bands = 0;
      for (std::size_t n = order.size() > 16 ? order.size() - 16 : 0; n < order.size(); ++n) {
        const Rect& r = rects[order[n]];
        double w = -1, b = -1;
        for (int pass = 0; pass < o.repeat; ++pass) {
          const double tw = time_render(renderer, r, nullptr), tb = time_bands(renderer, r, 1);
          keep_fastest(w, tw);
          keep_fastest(b, tb);
        }
        whole += w;
        banded += b;
        extra_bands += r.height() - 1;
      }
      p.band_call_s = extra_bands > 0 ? std::max(0.0, (banded - whole) / extra_bands) : 0.0;
    }
    order.resize(std::min<std::size_t>(order.size(), 16));
    constexpr int kHeights[] = {1, 4, 16};
    constexpr int kDecide = 1;  // the height the decision is made at: 4 rows
    auto& bc = p.band_check;
    bc.rows = kHeights[kDecide];
    bc.tiles = static_cast<int>(order.size());
    p.band_repeats.clear();
    for (int rows : kHeights) p.band_repeats.push_back({rows, 0, 0, 0});
    std::vector<double> row_work(std::size(kHeights), 0.0);  // sum over the tiles of (bands - 1) * whole / rows
    for (const std::size_t i : order) {
      double whole = -1, separate = -1;
      double banded[std::size(kHeights)];
      std::fill(std::begin(banded), std::end(banded), -1.0);  // none yet (keep_fastest)
      for (int pass = 0; pass < o.repeat; ++pass) {
        const double w = time_render(renderer, rects[i], nullptr);
        keep_fastest(whole, w);
        for (std::size_t h = 0; h < std::size(kHeights); ++h) {
          const double b = time_bands(renderer, rects[i], kHeights[h]);
          keep_fastest(banded[h], b);
        }
        const double s = time_separate_bands(renderer, rects[i], bc.rows);
        keep_fastest(separate, s);
      }
      for (std::size_t h = 0; h < std::size(kHeights); ++h) {
        auto& r = p.band_repeats[h];
        const int nbands = (rects[i].height() + r.rows - 1) / r.rows;
        r.bands += nbands;
        r.banded_s += banded[h];
        row_work[h] += double(nbands - 1) * whole / rects[i].height();
      }
      bc.whole_s += whole;
      bc.separate_s += separate;
    }
    for (std::size_t h = 0; h < std::size(kHeights); ++h) {
      auto& r = p.band_repeats[h];
      const double calls = p.band_call_s * double(r.bands - bc.tiles);  // every band after each tile's first
      r.rows_repeated = row_work[h] > 0 ? std::max(0.0, (r.banded_s - bc.whole_s - calls) / row_work[h]) : 0.0;
    }
    bc.banded_s = p.band_repeats[kDecide].banded_s;
    bc.bands = p.band_repeats[kDecide].bands;
    p.shared_bands = std::abs(bc.banded_s - bc.whole_s) < std::abs(bc.banded_s - bc.separate_s);
  }
  if (o.probe_size >= 0) measure_probes(renderer, p, o);
  p.fit_model();
  p.measure_s = seconds_since(t0);
  return p;
}

Profile profile_from_costs(int width, int height, std::span<const double> seconds, double per_task_s,
                           const std::string& source) {
  if (width < 1 || height < 1)
    throw InputError(source + ": " + std::to_string(width) + "x" + std::to_string(height) + " is empty");
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (n > kMaxCostImagePixels)
    throw InputError(source + ": " + std::to_string(width) + "x" + std::to_string(height) + " is more than " +
                     std::to_string(kMaxCostImagePixels) + " pixels (2048 x 2048)");
  if (seconds.size() != n)
    throw InputError(source + ": " + std::to_string(seconds.size()) + " values for " + std::to_string(width) + "x" +
                     std::to_string(height) + " pixels");
  if (!(per_task_s >= 0 && per_task_s <= 1)) throw InputError(source + ": the per-task cost must be in 0..1 s");
  double total = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(std::isfinite(seconds[i]) && seconds[i] >= 0 && seconds[i] <= 1e3))
      throw InputError(source + ": pixel (" + std::to_string(i % static_cast<std::size_t>(width)) + ", " +
                       std::to_string(i / static_cast<std::size_t>(width)) +
                       ") is not a cost in 0..1000 s (NaN, infinite or negative?)");
    total += seconds[i];
  }
  if (!(total > 0)) throw InputError(source + ": every pixel costs 0 s");
  Profile p;
  p.source = source;
  p.width = width;
  p.height = height;
  Calibration cells;  // cells of one pixel: the image itself
  cells.size = 1;
  cells.time_s.assign(seconds.begin(), seconds.end());
  cells.counters.resize(n);
  p.calibration.push_back(std::move(cells));
  p.task_overhead_s = per_task_s;
  p.fit_model();  // no estimates, no probes: the additive model, exact on whole pixels
  return p;
}

std::vector<double> cost_image_from_trace(const sched::Trace& trace, int width, int height,
                                          std::span<const double> weights) {
  if (width < 1 || height < 1)
    throw UsageError("cost image: " + std::to_string(width) + "x" + std::to_string(height) + " is empty");
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (!weights.empty() && weights.size() != n)
    throw UsageError("cost image: " + std::to_string(weights.size()) + " weights for " + std::to_string(n) + " pixels");
  auto weight = [&](int x, int y) {
    const double w =
        weights[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)];
    return std::isfinite(w) && w > 0 ? w : 0.0;
  };
  std::vector<double> out(n, 0.0);
  for (const auto& t : trace.tasks) {
    const Rect r{std::max(t.rect.x0, 0), std::max(t.rect.y0, 0), std::min(t.rect.x1, width),
                 std::min(t.rect.y1, height)};
    if (r.empty()) continue;
    const double seconds = std::max(0.0, t.end_s - t.start_s);
    double total = 0;
    if (!weights.empty())
      for (int y = r.y0; y < r.y1; ++y)
        for (int x = r.x0; x < r.x1; ++x) total += weight(x, y);
    const double even = seconds / (static_cast<double>(r.width()) * static_cast<double>(r.height()));
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x)
        out[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)] +=
            total > 0 ? seconds * (weight(x, y) / total) : even;
  }
  return out;
}

std::vector<ValidationCase> validation_cases(int width, int height) {
  using sched::TileSpec;
  std::vector<ValidationCase> out;
  for (int n : {4, 8, 16, 32})
    out.push_back(
        {std::to_string(n) + "x" + std::to_string(n), sched::make_tiles(width, height, TileSpec::by_count(n, n))});
  out.push_back({"64x64px", sched::make_tiles(width, height, TileSpec::by_size(64, 64))});
  const auto tiles = sched::make_tiles(width, height, TileSpec::by_count(8, 8));
  for (int rows : {1, 4, 16}) out.push_back({"8x8 bands of " + std::to_string(rows) + " rows", tiles, rows});
  return out;
}

std::vector<ValidationResult> validate_profile(const Profile& profile, sched::TileRenderer& renderer,
                                               const std::vector<ValidationCase>& cases, int repeat) {
  std::vector<ValidationResult> out;
  for (const auto& vc : cases) {
    ValidationResult res;
    res.name = vc.name;
    res.tasks = vc.rects.size();
    res.rects = vc.rects;
    res.measured_s.assign(vc.rects.size(), 0.0);
    for (int pass = 0; pass < std::max(repeat, 1); ++pass)
      for (const std::size_t i : pass_order(pass, vc.rects)) {
        const double s = vc.band_rows > 0 ? time_bands(renderer, vc.rects[i], vc.band_rows)
                                          : time_render(renderer, vc.rects[i], nullptr);
        if (pass == 0 || s < res.measured_s[i]) res.measured_s[i] = s;
      }
    std::vector<double> rel;
    for (std::size_t i = 0; i < vc.rects.size(); ++i) {
      const Rect& r = vc.rects[i];
      double pred = 0;
      if (vc.band_rows > 0)
        for (int y = r.y0; y < r.y1; y += vc.band_rows)
          pred += profile.predict_band_s(r, y, std::min(y + vc.band_rows, r.y1));
      else pred = profile.predict_s(r);
      res.predicted_s.push_back(pred);
      res.measured_total_s += res.measured_s[i];
      res.predicted_total_s += pred;
      if (res.measured_s[i] > 0) rel.push_back(std::abs(pred - res.measured_s[i]) / res.measured_s[i]);
    }
    {
      std::vector<std::pair<double, double>> by_err;  // (relative error, measured seconds)
      for (std::size_t i = 0; i < vc.rects.size(); ++i)
        if (res.measured_s[i] > 0)
          by_err.push_back({std::abs(res.predicted_s[i] - res.measured_s[i]) / res.measured_s[i], res.measured_s[i]});
      std::sort(by_err.begin(), by_err.end());
      double acc = 0;
      for (const auto& [e, t] : by_err) {
        acc += t;
        if (acc <= 0.5 * res.measured_total_s) res.work_median_rel = e;
        if (acc <= 0.9 * res.measured_total_s) res.work_p90_rel = e;
      }
    }
    res.median_rel = quantile(rel, 0.5);
    res.p90_rel = quantile(rel, 0.9);
    res.max_rel = rel.empty() ? 0 : *std::max_element(rel.begin(), rel.end());
    out.push_back(std::move(res));
  }
  return out;
}

// ---------------------------------------------------------------- JSON

namespace {
nlohmann::json fit_json(const FitError& f) {
  return {{"samples", f.samples},
          {"median_rel_err", f.median_rel},
          {"p90_rel_err", f.p90_rel},
          {"max_rel_err", f.max_rel},
          {"r2", f.r2}};
}
}  // namespace

nlohmann::json Profile::to_json() const {
  using nlohmann::json;
  json j;
  j["format"] = "parzsweep-profile";
  j["version"] = 1;
  j["source"] = source;
  j["image"] = {{"width", width}, {"height", height}};
  j["block"] = block;
  j["task_overhead_s"] = task_overhead_s;
  if (sync.measured()) j["synchronisation"] = sync.to_json();
  j["measure_s"] = measure_s;
  j["shared_bands"] = shared_bands;
  j["band_call_s"] = band_call_s;
  j["band_repeats"] = json::array();
  for (const auto& r : band_repeats)
    j["band_repeats"].push_back(
        {{"rows", r.rows}, {"banded_s", r.banded_s}, {"bands", r.bands}, {"rows_repeated", r.rows_repeated}});
  j["band_check"] = {{"tiles", band_check.tiles},       {"rows", band_check.rows},
                     {"bands", band_check.bands},       {"whole_s", band_check.whole_s},
                     {"banded_s", band_check.banded_s}, {"separate_s", band_check.separate_s}};
  json fitted = {{"kind", model_name(kind)}, {"cell_call_s", cell_call_s},  {"margin_px", margin},
                 {"fit", fit_json(fit)},     {"candidates", json::array()}, {"sizes", json::array()}};
  for (const auto& c : candidates) {
    json groups = json::array();
    for (const auto& g : c.groups)
      groups.push_back(
          {{"group", g.name}, {"tasks", g.tasks}, {"median_rel_err", g.median_rel}, {"p90_rel_err", g.p90_rel}});
    fitted["candidates"].push_back({{"kind", model_name(c.kind)},
                                    {"margin_px", c.margin},
                                    {"score", c.score},
                                    {"chosen", c.kind == kind},
                                    {"probes", groups}});
  }
  for (const auto& m : models)
    fitted["sizes"].push_back({{"size", m.size},
                               {"per_call_s", m.per_call},
                               {"per_point_s", m.per_point},
                               {"per_fragment_s", m.per_fragment},
                               {"per_segment_s", m.per_segment},
                               {"per_excess", m.per_excess},
                               {"empty_block_s", m.empty},
                               {"empty_excess", m.empty_excess},
                               {"fit", fit_json(m.fit)}});
  fitted["empty"] = {{"call_s", empty_call},
                     {"per_pixel_s", empty_per_pixel},
                     {"per_row_s", empty_per_row},
                     {"fit", fit_json(empty_fit)}};
  j["model"] = std::move(fitted);
  json grids = json::array();
  for (const auto& cal : calibration) {
    json g = {{"size", cal.size}, {"time_s", cal.time_s}};
    for (const char* k : {"points", "faces", "fragments", "segments", "early_terminated"}) g[k] = json::array();
    for (const auto& c : cal.counters) {
      g["points"].push_back(c.points);
      g["faces"].push_back(c.faces);
      g["fragments"].push_back(c.fragments);
      g["segments"].push_back(c.segments);
      g["early_terminated"].push_back(c.early_terminated);
    }
    grids.push_back(std::move(g));
  }
  j["calibration"] = std::move(grids);
  json probe_rects = json::array(), probe_rows = json::array(), probe_times = json::array();
  for (const auto& pr : probes) {
    probe_rects.push_back({pr.task.x0, pr.task.y0, pr.task.x1, pr.task.y1});
    probe_rows.push_back(pr.band_rows);
    probe_times.push_back(pr.time_s);
  }
  j["probes"] = {{"rects", probe_rects}, {"band_rows", probe_rows}, {"time_s", probe_times}};
  if (!row_time_s.empty()) j["row_time_s"] = row_time_s;
  json d = json::array();
  for (double v : density) {
    if (v == std::floor(v) && std::abs(v) < 9e15) d.push_back(static_cast<std::int64_t>(v));
    else d.push_back(v);
  }
  j["density"] = std::move(d);
  return j;
}

namespace {
const nlohmann::json& need(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw InputError("profile: missing key '" + where + key + "'");
  return j.at(key);
}
double num(const nlohmann::json& j, const char* key, const std::string& where) {
  const auto& v = need(j, key, where);
  if (!v.is_number()) throw InputError("profile: '" + where + key + "' must be a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw InputError("profile: '" + where + key + "' must be finite");
  return d;
}
int integer(const nlohmann::json& j, const char* key, const std::string& where, int lo, int hi) {
  const double d = num(j, key, where);
  if (d != std::floor(d) || d < lo || d > hi)
    throw InputError("profile: '" + where + key + "' must be an integer in " + std::to_string(lo) + ".." +
                     std::to_string(hi));
  return static_cast<int>(d);
}
double seconds(const nlohmann::json& j, const char* key, const std::string& where, double hi = 1e6) {
  const double d = num(j, key, where);
  if (!(d >= 0 && d <= hi)) {
    char b[64];
    std::snprintf(b, sizeof b, "' must be in 0..%g s, not %g", hi, d);
    throw InputError("profile: '" + where + key + b);
  }
  return d;
}
std::vector<double> numbers(const nlohmann::json& j, const char* key, const std::string& where, std::size_t n,
                            double max = 9e18) {
  const auto& v = need(j, key, where);
  if (!v.is_array() || v.size() != n)
    throw InputError("profile: '" + where + key + "' must be an array of " + std::to_string(n) + " numbers");
  std::vector<double> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    // counters at most 9e18 (they are cast to 64-bit integers), times at most 1e6 s
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>()) || v[i].get<double>() < 0 || v[i].get<double>() > max) {
      char b[32];
      std::snprintf(b, sizeof b, "%g", max);
      throw InputError("profile: '" + where + key + "[" + std::to_string(i) + "]' must be a number in 0.." + b);
    }
    out.push_back(v[i].get<double>());
  }
  return out;
}
}  // namespace

Profile Profile::from_json(const nlohmann::json& j, const std::string& source) try {
  if (!j.is_object() || !j.contains("format") || !j["format"].is_string() || j["format"] != "parzsweep-profile")
    throw InputError("profile: not a parzsweep profile (key 'format' must be \"parzsweep-profile\")");
  if (integer(j, "version", "", 1, 1000) != 1) throw InputError("profile: unsupported version (this build reads 1)");
  Profile p;
  if (j.contains("source")) {
    if (!j["source"].is_string()) throw InputError("profile: 'source' must be a string");
    p.source = j["source"].get<std::string>();
  }
  const auto& img = need(j, "image", "");
  constexpr int kMaxSide = 1 << 16;
  p.width = integer(img, "width", "image.", 1, kMaxSide);
  p.height = integer(img, "height", "image.", 1, kMaxSide);
  p.block = integer(j, "block", "", 0, kMaxSide);
  // Times in a profile are seconds of one frame's pieces: 0..1e6 s (a negative task overhead
  // made tasks end before they began; 1e308 made every metric overflow to null).
  p.task_overhead_s = seconds(j, "task_overhead_s", "", 1);
  p.measure_s = j.contains("measure_s") ? seconds(j, "measure_s", "") : 0.0;
  if (j.contains("synchronisation")) p.sync = SyncModel::from_json(j["synchronisation"]);
  if (j.contains("shared_bands")) {  // absent in profiles older than shared shafts: bands priced alone
    if (!j["shared_bands"].is_boolean()) throw InputError("profile: 'shared_bands' must be true or false");
    p.shared_bands = j["shared_bands"].get<bool>();
  }
  if (j.contains("band_call_s")) {
    p.band_call_s = num(j, "band_call_s", "");
    if (!(p.band_call_s >= 0 && p.band_call_s <= 1)) throw InputError("profile: 'band_call_s' must be in 0..1 s");
  }
  auto repeated = [](double v, const std::string& key) {
    if (!(v >= 0 && v <= 1e6)) throw InputError("profile: '" + key + "' must be in 0..1e6");
    return v;
  };
  if (j.contains("band_repeats")) {
    const auto& br = j["band_repeats"];
    if (!br.is_array()) throw InputError("profile: 'band_repeats' must be an array");
    for (std::size_t i = 0; i < br.size(); ++i) {
      const std::string where = "band_repeats[" + std::to_string(i) + "].";
      Profile::BandRepeat r;
      r.rows = integer(br[i], "rows", where, 1, 1 << 16);
      if (!p.band_repeats.empty() && r.rows <= p.band_repeats.back().rows)
        throw InputError("profile: '" + where + "rows' must increase");
      r.banded_s = seconds(br[i], "banded_s", where);
      r.bands = integer(br[i], "bands", where, 0, 1 << 30);
      r.rows_repeated = repeated(num(br[i], "rows_repeated", where), where + "rows_repeated");
      p.band_repeats.push_back(r);
    }
  } else if (j.contains("band_rows_repeated")) {  // profiles before band_repeats: one height, band_check's
    const int rows = j.contains("band_check") ? integer(j["band_check"], "rows", "band_check.", 0, 1 << 16) : 4;
    p.band_repeats.push_back(
        {std::max(rows, 1), 0, 0, repeated(num(j, "band_rows_repeated", ""), "band_rows_repeated")});
  }
  if (j.contains("band_check")) {
    const auto& bc = j["band_check"];
    p.band_check = {seconds(bc, "whole_s", "band_check."),
                    seconds(bc, "banded_s", "band_check."),
                    seconds(bc, "separate_s", "band_check."),
                    integer(bc, "tiles", "band_check.", 0, 1 << 30),
                    integer(bc, "rows", "band_check.", 0, 1 << 16),
                    bc.contains("bands") ? integer(bc, "bands", "band_check.", 0, 1 << 30) : 0};
  }
  const auto& grids = need(j, "calibration", "");
  if (!grids.is_array() || grids.empty()) throw InputError("profile: 'calibration' must be a non-empty array");
  for (std::size_t g = 0; g < grids.size(); ++g) {
    const std::string where = "calibration[" + std::to_string(g) + "].";
    Calibration cal;
    cal.size = integer(grids[g], "size", where, 1, kMaxSide);
    // the grid's tile count from the sizes alone, checked against the file's arrays before
    // any tile is built (a 3 KB profile declaring 65536^2 pixels in 1-pixel tiles asked 4.3e9)
    const std::size_t n = static_cast<std::size_t>((p.width + cal.size - 1) / cal.size) *
                          static_cast<std::size_t>((p.height + cal.size - 1) / cal.size);
    cal.time_s = numbers(grids[g], "time_s", where, n, 1e6);
    const auto pts = numbers(grids[g], "points", where, n), faces = numbers(grids[g], "faces", where, n),
               frag = numbers(grids[g], "fragments", where, n), seg = numbers(grids[g], "segments", where, n),
               et = numbers(grids[g], "early_terminated", where, n);
    cal.counters.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      cal.counters[i] = {static_cast<std::uint64_t>(pts[i]), static_cast<std::uint64_t>(faces[i]),
                         static_cast<std::uint64_t>(frag[i]), static_cast<std::uint64_t>(seg[i]),
                         static_cast<std::uint64_t>(et[i])};
    p.calibration.push_back(std::move(cal));
  }
  const auto& d = need(j, "density", "");
  if (!d.is_array() || (!d.empty() && d.size() != static_cast<std::size_t>(p.width) * p.height))
    throw InputError("profile: 'density' must be empty or hold width*height numbers");
  if (!d.empty()) p.density = numbers(j, "density", "", d.size());
  if (j.contains("row_time_s")) {
    const std::size_t n =
        static_cast<std::size_t>((p.width + p.calibration.front().size - 1) / p.calibration.front().size) *
        static_cast<std::size_t>(p.height);
    p.row_time_s = numbers(j, "row_time_s", "", n, 1e6);
  }
  if (j.contains("probes")) {  // absent in profiles from before them: the model is not chosen
    const auto& pj = j["probes"];
    const auto& rects = need(pj, "rects", "probes.");
    if (!rects.is_array() || rects.size() > (1u << 20))
      throw InputError("profile: 'probes.rects' must be an array of at most 2^20 rects");
    const std::size_t n = rects.size();
    const auto rows = numbers(pj, "band_rows", "probes.", n, double(p.height));
    const auto times = numbers(pj, "time_s", "probes.", n, 1e6);
    for (std::size_t i = 0; i < n; ++i) {
      const auto& r = rects[i];
      auto coord = [&](std::size_t k, int hi) {
        if (!r.is_array() || r.size() != 4 || !r[k].is_number_integer() || r[k].get<std::int64_t>() < 0 ||
            r[k].get<std::int64_t>() > hi)
          throw InputError("profile: 'probes.rects[" + std::to_string(i) +
                           "]' must be [x0, y0, x1, y1], integers inside the image");
        return static_cast<int>(r[k].get<std::int64_t>());
      };
      const Rect rect{coord(0, p.width), coord(1, p.height), coord(2, p.width), coord(3, p.height)};
      if (rect.x1 <= rect.x0 || rect.y1 <= rect.y0)
        throw InputError("profile: 'probes.rects[" + std::to_string(i) + "]' is empty");
      if (rows[i] != std::floor(rows[i]))
        throw InputError("profile: 'probes.band_rows[" + std::to_string(i) + "]' must be an integer");
      p.probes.push_back({rect, static_cast<int>(rows[i]), times[i]});
    }
  }
  if (j.contains("validation")) {  // written by profile --validate: the held-out error
    const auto& v = j["validation"];
    if (!v.is_array()) throw InputError("profile: 'validation' must be an array");
    p.held_out.measured = !v.empty();
    p.held_out.tilings = v.size();
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string where = "validation[" + std::to_string(i) + "].";
      p.held_out.worst_median_rel = std::max(p.held_out.worst_median_rel, num(v[i], "median_rel_err", where));
      p.held_out.worst_p90_rel = std::max(p.held_out.worst_p90_rel, num(v[i], "p90_rel_err", where));
    }
    if (j.contains("validation_warning")) {
      if (!j["validation_warning"].is_string()) throw InputError("profile: 'validation_warning' must be a string");
      p.held_out.warning = j["validation_warning"].get<std::string>();
    }
  }
  p.fit_model();  // the fit is a function of the measurements: recomputed, never trusted from the file
  return p;
} catch (const InputError& e) {
  if (source.empty()) throw;
  throw InputError(source + ": " + e.what());
}

std::string validation_warning(const std::vector<ValidationResult>& results) {
  std::string missed;
  std::size_t n = 0;
  for (const auto& r : results) {
    if (r.median_rel <= kValidationMedianLimit && r.p90_rel <= kValidationP90Limit) continue;
    char b[160];
    std::snprintf(b, sizeof b, "%s%s (median %.1f%%, p90 %.1f%%)", n ? ", " : "", r.name.c_str(), 100 * r.median_rel,
                  100 * r.p90_rel);
    missed += b;
    ++n;
  }
  if (n == 0) return {};
  return "the cost model misses its goal (median <= 10%, p90 <= 25%) on " + std::to_string(n) + " of " +
         std::to_string(results.size()) + " validation tilings: " + missed +
         ". Host noise or a model that does not fit this renderer: rerun on an idle core (taskset -c 0, --repeat 5); "
         "if it stays, simulated results of this scene carry that error (docs/simulator.md)";
}

}  // namespace parz::analysis
