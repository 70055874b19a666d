// The analysis module: metrics on hand-made traces, the cost model on costs with a known
// answer, profiles through JSON, and the simulator's invariants over the whole registry
// (a new policy is picked up with no change here), its determinism, its deadlock report, and
// the work-stealing model against the real policy on a sleeping renderer.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <thread>

#include "parz/analysis/common_bound.hpp"
#include "parz/analysis/html_report.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/profile.hpp"
#include "parz/analysis/rank_sim.hpp"
#include "parz/analysis/report.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "support/trace_check.hpp"

using namespace parz;
using sched::Rect;

namespace {

/// One calibration grid per size: each rect's points summed from p's density, its time
/// time(rect, points, grid size, index in the grid).
template <class Time>
void add_calibration(analysis::Profile& p, const std::vector<int>& sizes, Time time) {
  for (int s : sizes) {
    analysis::Calibration cal;
    cal.size = s;
    for (const auto& r : p.grid(s)) {
      double pts = 0;
      for (int y = r.y0; y < r.y1; ++y)
        for (int x = r.x0; x < r.x1; ++x) pts += p.density[static_cast<std::size_t>(y) * p.width + x];
      sched::Counters ct;
      ct.points = static_cast<std::uint64_t>(pts);
      cal.counters.push_back(ct);
      cal.time_s.push_back(time(r, pts, s, cal.time_s.size()));
    }
    p.calibration.push_back(std::move(cal));
  }
}

/// A profile whose every calibration rect costs exactly c + k * points, with points = the
/// sum of a per-pixel density (margin 0, no blocks): the fit must find c and k.
/// hot_far: the hot spot in the opposite (bottom-right) corner, as after the camera moved
analysis::Profile linear_profile(int w, int h, double c, double k, std::vector<int> sizes = {4, 8, 16},
                                 bool hot_far = false) {
  analysis::Profile p;
  p.width = w;
  p.height = h;
  p.density.resize(static_cast<std::size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)  // a hot spot in one corner, a little everywhere else
      p.density[static_cast<std::size_t>(y) * w + x] =
          (hot_far ? (x >= w - w / 4 && y >= h - h / 3) : (x < w / 4 && y < h / 3)) ? 40.0
                                                                                    : double((x * 7 + y * 3) % 5 + 1);
  add_calibration(p, sizes, [&](const Rect&, double pts, int, std::size_t) { return c + k * pts; });
  p.task_overhead_s = 0;
  p.fit_model();
  return p;
}

/// Every policy with its defaults and with each of its stress parameter sets (PolicyTraits).
std::vector<std::string> policy_specs() { return policies::builtin_registry().contract_specs(); }

/// The policy a spec names renders its tasks in bands (PolicyTraits::bands).
bool banded(const std::string& spec) { return policies::builtin_registry().parse_spec(spec).first->traits.bands; }

double sum_costs(const analysis::Profile& p, const sched::Trace& t) {
  double s = 0;
  for (const auto& task : t.tasks) s += p.predict_s(task.rect) + p.task_overhead_s;
  return s;
}

}  // namespace

TEST_CASE("metrics of a hand-made trace", "[unit][analysis]") {
  sched::Trace t;
  t.threads = 2;
  t.work_begin_s = 0;
  t.work_end_s = 10;
  t.frame_s = 10;
  auto task = [](int w, double a, double b) {
    sched::TaskRecord r;
    r.worker = w, r.start_s = a, r.end_s = b, r.rect = r.assigned = {0, 0, 1, 1};
    return r;
  };
  t.tasks = {task(0, 0, 6), task(0, 6, 10), task(1, 0, 2)};
  t.events = {{sched::EventKind::steal, 1, 0, {0, 0, 1, 1}, 1.0}};
  const auto m = analysis::frame_metrics(t);
  CHECK(m.work_s == Approx(12));
  CHECK(m.makespan_s == Approx(10));
  CHECK(m.lower_bound_s == Approx(6));  // max(12 / 2, longest task 6)
  CHECK(m.efficiency == Approx(0.6));
  CHECK(m.makespan_over_lb == Approx(10.0 / 6));
  CHECK(m.imbalance_max_over_mean == Approx(10.0 / 6));
  CHECK(m.relative_imbalance == Approx(1 - 12.0 / 20));
  CHECK(m.workers[1].idle_s == Approx(8));
  CHECK(m.steals == 1);
}

TEST_CASE("the cost model recovers a known linear cost and prices unseen rects", "[unit][analysis]") {
  const double c = 3e-6, k = 2e-8;
  const auto p = linear_profile(96, 80, c, k);
  REQUIRE(p.models.size() == 3);
  for (const auto& m : p.models) {
    CHECK(m.per_point == Approx(k).epsilon(1e-6));
    CHECK(m.fit.median_rel < 1e-6);
  }
  CHECK(p.margin == 0);
  // rects of sizes and places the fit never saw
  for (const Rect r : {Rect{3, 5, 50, 41}, Rect{0, 0, 96, 1}, Rect{90, 70, 96, 80}}) {
    double pts = 0;
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) pts += p.density[static_cast<std::size_t>(y) * 96 + x];
    INFO("rect " << sched::to_string(r));
    CHECK(p.predict_s(r) == Approx(c + k * pts).epsilon(1e-6));
    CHECK(p.predict_counters(r).points == static_cast<std::uint64_t>(std::llround(pts)));
  }
  // the renderer-style estimates a policy reads per frame: the points inside each rect, the
  // part of a rect outside the image counting nothing (1e-12: the table's sums of doubles)
  const std::vector<Rect> rects = {Rect{3, 5, 50, 41}, Rect{90, 70, 100, 85}, Rect{-4, -2, 6, 3}, Rect{10, 10, 10, 20}};
  const auto est = p.estimate_points(rects);
  REQUIRE(est.size() == rects.size());
  for (std::size_t i = 0; i < rects.size(); ++i) {
    double pts = 0;
    for (int y = std::max(0, rects[i].y0); y < std::min(80, rects[i].y1); ++y)
      for (int x = std::max(0, rects[i].x0); x < std::min(96, rects[i].x1); ++x)
        pts += p.density[static_cast<std::size_t>(y) * 96 + x];
    INFO("rect " << sched::to_string(rects[i]));
    CHECK(est[i] == Approx(pts).epsilon(1e-12).margin(1e-9));
  }
  CHECK(est[3] == 0);  // an empty rect
}

TEST_CASE("the cost model prices blocks without a point by their pixels, rows and the cells' excess",
          "[unit][analysis]") {
  // Points in the lower right only (x >= 48, y >= 40). A rect without a point costs e0 + e1 *
  // pixels + e2 * rows, plus, in strips above and left of the data (x >= 48 and y in [24, 40); x in [40,
  // 48) and y >= 40: a shaft walking bricks that hold no point of it),
  // an irregular extra per finest cell of the strip for the finest grid and k_g times the
  // strip cells' excess for the coarser grids (cells of one rect share its walk). The fit must
  // find e0, e1, e2 and each k_g (three square sizes tell 1, pixels and rows apart), and price rects it never saw. With
  // excess above the data and beside it, the summed-area table's four-corner differences leave the rects with points a
  // rounding-sized excess that is not there (on fuel it made the finest grid's per_excess 2e12).
  const int w = 96, h = 80;
  const double c = 3e-6, k = 2e-8, e0 = 4e-8, e1 = 1.5e-9, e2 = 6e-9;
  const std::map<int, double> kg = {{4, 1.0}, {8, 0.5}, {16, 0.25}};
  analysis::Profile p;
  p.width = w;
  p.height = h;
  p.density.assign(static_cast<std::size_t>(w) * h, 0.0);
  for (int y = 40; y < h; ++y)
    for (int x = w / 2; x < w; ++x) p.density[static_cast<std::size_t>(y) * w + x] = double((x * 7 + y * 3) % 5 + 1);
  auto extra = [](int cx, int cy) { return 1e-7 * (3 + std::sin(0.7 * cx + 1.3 * cy)); };  // per 4-pixel strip cell
  auto strip_excess = [&](const Rect& r) {  // the strip's extra under r, by area of each 4-pixel cell
    double e = 0;
    for (int cy = 6; cy < 20; ++cy)
      for (int cx = 10; cx < 24; ++cx) {
        if (cy < 10 ? cx < 12 : cx >= 12) continue;  // above the data, or left of it
        const int ox = std::min(r.x1, 4 * cx + 4) - std::max(r.x0, 4 * cx),
                  oy = std::min(r.y1, 4 * cy + 4) - std::max(r.y0, 4 * cy);
        if (ox > 0 && oy > 0) e += extra(cx, cy) * ox * oy / 16.0;
      }
    return e;
  };
  auto empty_cost = [&](const Rect& r, double kr) {
    return e0 + e1 * r.area() + e2 * r.height() + kr * strip_excess(r);
  };
  add_calibration(p, {4, 8, 16}, [&](const Rect& r, double pts, int size, std::size_t i) {
    // the rects with points a little off the line (as measured times are), so that a column
    // of rounding noise could absorb the residual
    const double wobble = 1 + 0.05 * std::sin(1.7 * double(i));
    return pts > 0 ? (c + k * pts) * wobble : empty_cost(r, kg.at(size));
  });
  p.fit_model();
  CHECK(p.empty_call == Approx(e0).epsilon(1e-6));
  CHECK(p.empty_per_pixel == Approx(e1).epsilon(1e-6));
  CHECK(p.empty_per_row == Approx(e2).epsilon(1e-6));
  REQUIRE(p.models.size() == 3);
  for (const auto& m : p.models) {
    INFO("grid " << m.size);
    CHECK(m.empty_excess == Approx(kg.at(m.size)).epsilon(1e-6));
    CHECK(m.per_excess < 1e-6);      // the rects with points have no excess
    CHECK(m.fit.median_rel < 0.05);  // and cost c + k * points, within the wobble
  }
  CHECK(p.empty_fit.median_rel < 1e-6);
  // far from the data, sizes the fit never saw; and in the strip, at a side between two grids
  // (12 px: log2 interpolation between the 8 and 16-pixel grids' k)
  for (const Rect r : {Rect{0, 10, 30, 50}, Rect{38, 0, 39, 80}, Rect{0, 64, 32, 80}})
    CHECK(p.predict_s(r) == Approx(empty_cost(r, 0)).epsilon(1e-6));
  const Rect near{50, 28, 62, 40};
  const double f = (std::log2(12.0) - 3) / (4 - 3);
  CHECK(p.predict_s(near) == Approx(empty_cost(near, (1 - f) * 0.5 + f * 0.25)).epsilon(1e-6));
}

TEST_CASE("a profile survives JSON and malformed ones are refused by key", "[unit][analysis]") {
  const auto p = linear_profile(40, 30, 1e-6, 1e-8);
  const auto q = analysis::Profile::from_json(p.to_json());
  for (const Rect r : {Rect{0, 0, 40, 30}, Rect{5, 6, 17, 9}}) CHECK(q.predict_s(r) == p.predict_s(r));
  auto j = p.to_json();
  j["calibration"][0]["time_s"].erase(0);
  CHECK_THROWS_WITH(analysis::Profile::from_json(j), Catch::Contains("calibration[0].time_s"));
  j = p.to_json();
  j["image"]["width"] = -3;
  CHECK_THROWS_WITH(analysis::Profile::from_json(j), Catch::Contains("image.width"));
  CHECK_THROWS_WITH(analysis::Profile::from_json(nlohmann::json::object()), Catch::Contains("format"));
}

TEST_CASE("what a band repeats is read at its height: measured heights interpolated in log2, ends held",
          "[unit][analysis]") {
  auto p = linear_profile(64, 64, 1e-6, 1e-8);
  p.shared_bands = true;
  p.band_repeats = {{1, 0, 0, 0.6}, {4, 0, 0, 0.2}, {16, 0, 0, 0.1}};
  p.band_call_s = 2e-8;
  CHECK(p.band_rows_repeated(1) == Approx(0.6));
  CHECK(p.band_rows_repeated(2) == Approx(0.4));  // halfway from 1 to 4 in log2
  CHECK(p.band_rows_repeated(8) == Approx(0.15));
  CHECK(p.band_rows_repeated(64) == Approx(0.1));
  // a band after the first pays its own cost and the repeat at its height on top of its share
  // of the task; the first band is the task's rows, nothing more
  const Rect task{0, 0, 64, 64};
  const double per_row = p.predict_s(task) / 64;
  CHECK(p.predict_band_s(task, 8, 9) - std::max(0.0, p.predict_s(task.rows(0, 9)) - p.predict_s(task.rows(0, 8))) ==
        Approx(2e-8 + 0.6 * per_row));
  CHECK(p.predict_band_s(task, 0, 4) == p.predict_s(task.rows(0, 4)));
  const auto q = analysis::Profile::from_json(p.to_json());
  REQUIRE(q.band_repeats.size() == 3);
  CHECK(q.band_rows_repeated(2) == p.band_rows_repeated(2));
  CHECK(q.band_call_s == p.band_call_s);
  // a profile from before band_repeats: its one number holds at every height
  auto j = p.to_json();
  j.erase("band_repeats");
  j["band_rows_repeated"] = 0.25;
  CHECK(analysis::Profile::from_json(j).band_rows_repeated(1) == 0.25);
  CHECK(analysis::Profile::from_json(j).band_rows_repeated(16) == 0.25);
  j = p.to_json();
  j["band_repeats"][1]["rows"] = 1;
  CHECK_THROWS_WITH(analysis::Profile::from_json(j), Catch::Contains("band_repeats[1].rows"));
  j = p.to_json();
  j["band_repeats"][2]["rows_repeated"] = -1;
  CHECK_THROWS_WITH(analysis::Profile::from_json(j), Catch::Contains("band_repeats[2].rows_repeated"));
}

TEST_CASE("simulator: every policy renders each rect once, conserves work and respects the bound",
          "[invariant][analysis]") {
  auto profile = linear_profile(128, 96, 2e-6, 3e-8);
  const bool shared = GENERATE(false, true);
  profile.shared_bands = shared;  // bands priced alone, or as what they add to their task
  INFO("shared_bands " << shared);
  const auto& reg = policies::builtin_registry();
  double total_points = 0;
  for (double d : profile.density) total_points += d;
  int runs = 0;
  // 1024 virtual workers are 1024 OS threads taking turns; under the thread sanitizer each
  // hand-over costs about 100x more, so the widest case there is 256 (the scheduling of many
  // workers is the same code; the 1024 case runs in every other build)
#if defined(__SANITIZE_THREAD__)
  constexpr int kWidest = 256;
#else
  constexpr int kWidest = 1024;
#endif
  for (const auto& spec : policy_specs()) {
    // shared bands change only the banded policies' prices: the others hand out whole tasks
    if (shared && !banded(spec)) continue;
    for (const auto& grid :
         {sched::TileSpec::by_count(4, 4), sched::TileSpec::by_count(16, 12), sched::TileSpec::by_size(7, 5)})
      for (int threads : {1, 2, 3, 8, 64, grid.kind == sched::TileSpec::Kind::size ? kWidest : 5}) {
        const auto tiles = sched::make_tiles(128, 96, grid);
        auto policy = reg.create(spec);
        const auto trace = analysis::simulate(*policy, profile, tiles, threads);
        INFO("reproduce: simulate policy " << spec << ", threads " << threads << ", tiles " << grid.str()
                                           << ", seed 1");
        REQUIRE(test::check_trace(trace, 128, 96) == "");
        const auto m = analysis::frame_metrics(trace);
        // the work is the model's price of what was rendered (virtual time has no noise);
        // banded tasks pay one block call per band on top, unless bands share their task's
        // set-up: then a task's bands add up to the task
        if (shared || (m.splits == 0 && m.shares == 0 && !banded(spec)))
          CHECK(m.work_s == Approx(sum_costs(profile, trace)).epsilon(1e-9));
        else CHECK(m.work_s >= sum_costs(profile, trace) * (1 - 1e-9));
        // points are additive at margin 0: every pixel's density counted once, however split
        CHECK(std::abs(double(m.counters.points) - total_points) <= double(m.tasks));
        CHECK(m.makespan_s >= m.lower_bound_s * (1 - 1e-12));
        if (threads == 1) CHECK(m.makespan_s == Approx(m.work_s).epsilon(1e-9));
        ++runs;
      }
  }
  std::printf("simulator contract: %d runs checked\n", runs);
}

namespace {
/// Spins `s` seconds (a cost the profile can time without sleep's coarse wake-ups).
void spin(double s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(s);
  while (std::chrono::steady_clock::now() < end) {}
}
/// Pays a set-up of 200 us per call plus 20 ns per pixel; with `share`, a task's bands pay
/// the set-up once.
class SetupRenderer final : public sched::TileRenderer {
 public:
  explicit SetupRenderer(bool share) : share_(share) {}
  sched::Counters render(const Rect& r) override {
    spin(2e-4 + 2e-8 * double(r.area()));
    sched::Counters k;
    k.points = static_cast<std::uint64_t>(r.area());  // what estimate_costs predicts
    return k;
  }
  sched::Counters render_bands(const Rect& r, sched::BandSource& bands) override {
    if (!share_) return TileRenderer::render_bands(r, bands);
    spin(2e-4);
    while (const auto b = bands.next_band()) spin(2e-8 * double(b->area()));
    return {};
  }
  std::vector<double> estimate_costs(std::span<const Rect> rects) override {  // a density: 1 per pixel
    std::vector<double> out;
    for (const auto& r : rects) out.push_back(double(r.area()));
    return out;
  }

 private:
  bool share_;
};
}  // namespace

namespace {
/// A renderer given as functions, for profiles built by hand: cost(rect) its true seconds,
/// counted(rect) the points it says it swept, density its per-pixel estimates. Calibration
/// grids and held-out probes (tiles of `probe` px whole, and bands of 1 and 4 rows of every
/// tile, each band a rect of its own: bands that do not share set-up) come from these. Without
/// estimates, the finest cells' rows are timed too (as measure_profile does).
template <class Cost, class Counted>
analysis::Profile hand_profile(int w, int h, std::vector<double> density, Cost cost, Counted counted, int probe = 11) {
  analysis::Profile p;
  p.width = w;
  p.height = h;
  p.density = std::move(density);
  for (int s : {4, 8, 16}) {
    analysis::Calibration cal;
    cal.size = s;
    for (const auto& r : p.grid(s)) {
      sched::Counters k;
      k.points = static_cast<std::uint64_t>(std::llround(counted(r)));
      cal.counters.push_back(k);
      cal.time_s.push_back(cost(r));
    }
    p.calibration.push_back(std::move(cal));
  }
  if (p.density.empty())
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; x += 4) p.row_time_s.push_back(cost(Rect{x, y, std::min(w, x + 4), y + 1}));
  for (const auto& t : sched::make_tiles(w, h, sched::TileSpec::by_size(probe, probe))) {
    p.probes.push_back({t, 0, cost(t)});
    for (int rows : {1, 4}) {
      double banded = 0;
      for (int y = t.y0; y < t.y1; y += rows) banded += cost(t.rows(y, std::min(y + rows, t.y1)));
      p.probes.push_back({t, rows, banded});
    }
  }
  p.fit_model();
  return p;
}

/// Sum of a per-pixel field over a rect grown by `grow` pixels, clipped to the image.
double field_sum(const std::vector<double>& f, int w, int h, const Rect& r, int grow = 0) {
  double s = 0;
  for (int y = std::max(0, r.y0 - grow); y < std::min(h, r.y1 + grow); ++y)
    for (int x = std::max(0, r.x0 - grow); x < std::min(w, r.x1 + grow); ++x)
      s += f[static_cast<std::size_t>(y) * w + x];
  return s;
}
}  // namespace

TEST_CASE("the model is chosen on held-out probes: a renderer with additive costs gets the additive model",
          "[unit][analysis]") {
  // Per-pixel costs constant inside each 4-px cell (so that the finest grid's cells, shared by
  // area, are exact) plus 2 us per call; estimates that are a monotone but not proportional
  // function of the cost and vary inside a cell (the hybrid then shares a cell's time
  // wrongly); counted points from another footprint than the estimates (the density model's
  // units and margin are both off). Only the additive model prices the probes exactly.
  const int w = 96, h = 80;
  const double call = 2e-6;
  std::vector<double> cost(static_cast<std::size_t>(w) * h), est(cost.size());
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int cx = x / 4, cy = y / 4;
      const double c = 1e-8 * (1 + (cx * 7 + cy * 3) % 11 + (cx > 12 && cy < 8 ? 40 : 0));
      cost[static_cast<std::size_t>(y) * w + x] = c;
      est[static_cast<std::size_t>(y) * w + x] = std::sqrt(c * 1e9) * (1.5 + std::sin(1.7 * x + 0.9 * y));
    }
  auto true_cost = [&](const Rect& r) { return call + field_sum(cost, w, h, r); };
  const auto p = hand_profile(w, h, est, true_cost, [&](const Rect& r) { return field_sum(est, w, h, r, 3); });
  REQUIRE(p.candidates.size() == 3);  // additive, hybrid, density
  CHECK(p.kind == analysis::ModelKind::additive);
  REQUIRE(p.chosen() != nullptr);
  CHECK(p.chosen()->score < 1e-6);
  for (const auto& c : p.candidates)
    if (c.kind != analysis::ModelKind::additive) CHECK(c.score > 0.01);  // the others could have won: they are off
  CHECK(p.cell_call_s == Approx(call).epsilon(1e-6));
  CHECK(p.model_warning().empty());
  // rects it never saw, thin bands at every row of the image included
  for (const Rect r : {Rect{3, 5, 50, 41}, Rect{0, 17, 96, 18}, Rect{90, 70, 96, 80}, Rect{37, 2, 38, 3}}) {
    INFO("rect " << sched::to_string(r));
    CHECK(p.predict_s(r) == Approx(true_cost(r)).epsilon(1e-9));
  }
  for (int y = 0; y < h; ++y)
    CHECK(p.predict_s(Rect{11, y, 44, y + 1}) == Approx(true_cost(Rect{11, y, 44, y + 1})).epsilon(1e-9));
  // the choice and the probes survive JSON (the fit is recomputed from the measurements)
  const auto q = analysis::Profile::from_json(p.to_json());
  CHECK(q.kind == p.kind);
  CHECK(q.probes.size() == p.probes.size());
  CHECK(q.predict_s(Rect{3, 5, 50, 41}) == p.predict_s(Rect{3, 5, 50, 41}));
  auto j = p.to_json();
  j["probes"]["rects"][3] = {0, 0, 200, 4};
  CHECK_THROWS_WITH(analysis::Profile::from_json(j), Catch::Contains("probes.rects[3]"));
  j = p.to_json();
  j["probes"]["time_s"][1] = -1;
  CHECK_THROWS_WITH(analysis::Profile::from_json(j), Catch::Contains("probes.time_s[1]"));
  // a profile without probes (as before them) is not chosen: the renderer's shape decides
  j = p.to_json();
  j.erase("probes");
  const auto old = analysis::Profile::from_json(j);
  CHECK(old.kind == analysis::ModelKind::density);
  CHECK(old.candidates.empty());
}

TEST_CASE("without estimates, a cell's time is shared down its rows by their measured times", "[unit][analysis]") {
  // Costs that change row by row inside each 4-px cell (as the Mandelbrot's do at the edge of
  // the set) and column by column only between cells: shared by the rows' times, every thin
  // band is exact; shared by area (rows not measured), a band is off by up to the cell's
  // spread.
  const int w = 96, h = 80;
  std::vector<double> cost(static_cast<std::size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      cost[static_cast<std::size_t>(y) * w + x] = 1e-8 * (1 + (y % 4) * (y % 4) * (1 + (x / 4) % 3));
  auto true_cost = [&](const Rect& r) { return 1e-6 + field_sum(cost, w, h, r); };
  const auto p = hand_profile(w, h, {}, true_cost, [](const Rect&) { return 0.0; });
  REQUIRE(p.candidates.size() == 1);
  CHECK(p.kind == analysis::ModelKind::additive);
  CHECK(p.chosen()->score < 1e-6);
  auto area = analysis::Profile::from_json([&] {
    auto j = p.to_json();
    j.erase("row_time_s");
    return j;
  }());
  double worst = 0, worst_area = 0;
  for (int y = 0; y < h; ++y) {
    const Rect band{8, y, 88, y + 1};
    worst = std::max(worst, std::abs(p.predict_s(band) / true_cost(band) - 1));
    worst_area = std::max(worst_area, std::abs(area.predict_s(band) / true_cost(band) - 1));
  }
  CHECK(worst < 1e-9);
  CHECK(worst_area > 0.5);
}

namespace {
/// Worker 0 renders one tile, then raises a flag and notifies; every other worker waits for
/// the flag, then renders a tile of its own: each waiter's task starts when it resumed.
class RaiseThenRender final : public sched::Policy {
 public:
  std::string name() const override { return "raise-then-render"; }
  void run(sched::FrameContext& ctx) override {
    raised_ = false;
    ctx.run_workers([&](int w) {
      const auto tiles = ctx.tiles();
      if (w == 0) {
        ctx.run_task(0, tiles[0]);
        {
          std::lock_guard lock(mutex_);
          raised_ = true;
        }
        ctx.notify_all();
      } else {
        std::unique_lock lock(mutex_);
        ctx.wait(lock, [&] { return raised_; });
        lock.unlock();
        ctx.run_task(w, tiles[static_cast<std::size_t>(w) % tiles.size()]);
      }
    });
  }

 private:
  std::mutex mutex_;
  bool raised_ = false;
};
}  // namespace

TEST_CASE("simulator: the executor's start and wake-up costs are charged where it pays them, never at P = 1",
          "[unit][analysis]") {
  auto p = linear_profile(128, 96, 2e-6, 3e-8);
  const auto tiles = sched::make_tiles(128, 96, sched::TileSpec::by_count(8, 8));
  analysis::SyncModel sync;
  std::vector<double> curve;
  // a convex start curve, the last worker 6.4 us late: all are waiting before worker 0's first
  // tile (about 20 us) ends
  for (int i = 0; i < analysis::SyncCosts::kStartPoints; ++i) curve.push_back(1e-7 * i * i);
  sync.at = {{4, curve, 3e-5, 1e-5}, {16, curve, 6e-5, 2e-5}};
  analysis::Profile q = p;
  q.sync = sync;
  // P = 1: nothing to start or wake, every policy's frame unchanged to the bit
  for (const auto& spec : policy_specs()) {
    auto a = policies::builtin_registry().create(spec), b = policies::builtin_registry().create(spec);
    INFO("policy " << spec);
    CHECK(analysis::simulate(*a, p, tiles, 1).work_end_s == analysis::simulate(*b, q, tiles, 1).work_end_s);
  }
  // P = 4: worker k's first task begins at the start curve read at k / 3
  {
    auto fifo = policies::builtin_registry().create("fifo");
    const auto t = analysis::simulate(*fifo, q, tiles, 4);
    std::vector<double> first(4, 1e9);
    for (const auto& task : t.tasks) first[task.worker] = std::min(first[task.worker], task.start_s);
    for (int k = 0; k < 4; ++k) {
      INFO("worker " << k);
      CHECK(first[k] == Approx(sync.start_offset_s(4, k)).margin(1e-12));
    }
    CHECK(sync.start_offset_s(4, 3) == Approx(curve.back()));
    CHECK(sync.start_offset_s(4, 0) == 0);
  }
  // the waiters a notify_all wakes resume wake_s + k * wake_step_s after it, in turn
  {
    auto resumed_after_raise = [&](const analysis::SimOptions& o) {
      RaiseThenRender policy;
      const auto t = analysis::simulate(policy, q, tiles, 4, o);
      double raised = 0;
      std::vector<double> resumed;
      for (const auto& task : t.tasks) {
        if (task.worker == 0) raised = task.end_s;
        else resumed.push_back(task.start_s);
      }
      for (double& r : resumed) r -= raised;
      std::sort(resumed.begin(), resumed.end());
      return resumed;
    };
    const auto resumed = resumed_after_raise({});
    REQUIRE(resumed.size() == 3);
    for (int k = 0; k < 3; ++k) CHECK(resumed[k] == Approx(3e-5 + k * 1e-5).margin(1e-12));
    analysis::SimOptions off;
    off.synchronisation = analysis::SyncCharge::off;
    for (const double r : resumed_after_raise(off)) CHECK(r == Approx(0).margin(1e-12));  // uncharged: at once
  }
  // measured on a machine of 4 cores: a simulation of 16 workers charges, by default, the
  // costs measured at 4 (a machine with a core per worker), and oversubscribed, those at 16
  {
    analysis::Profile four = q;
    four.sync.cores = 4;
    auto first_resume = [&](analysis::SyncCharge c) {
      analysis::SimOptions o;
      o.synchronisation = c;
      RaiseThenRender policy;
      const auto t = analysis::simulate(policy, four, tiles, 16, o);
      double raised = 0, first = 1e9;
      for (const auto& task : t.tasks) {
        if (task.worker == 0) raised = task.end_s;
        else first = std::min(first, task.start_s);
      }
      return first - raised;
    };
    CHECK(first_resume(analysis::SyncCharge::machine) == Approx(3e-5).margin(1e-12));
    CHECK(first_resume(analysis::SyncCharge::oversubscribed) == Approx(6e-5).margin(1e-12));
    CHECK(four.sync.charged_threads(16, analysis::SyncCharge::machine) == 4);
    CHECK(four.sync.charged_threads(2, analysis::SyncCharge::machine) == 2);
    CHECK(analysis::Profile::from_json(four.to_json()).sync.cores == 4);
  }
  // between measured counts, in log2 P; held beyond them
  CHECK(sync.costs(8).wake_s == Approx(4.5e-5));
  CHECK(sync.costs(64).wake_s == Approx(6e-5));
  CHECK(sync.costs(1).wake_s == 0);
  // through JSON, and refused by key when malformed
  const auto r = analysis::Profile::from_json(q.to_json());
  REQUIRE(r.sync.at.size() == 2);
  CHECK(r.sync.start_offset_s(16, 7) == q.sync.start_offset_s(16, 7));
  auto j = q.to_json();
  j["synchronisation"]["at"][1]["start_s"][3] = 0.0;  // below the one before
  CHECK_THROWS_WITH(analysis::Profile::from_json(j), Catch::Contains("synchronisation.at[1].start_s[3]"));
  j = q.to_json();
  j["synchronisation"]["at"][0]["wake_s"] = -1;
  CHECK_THROWS_WITH(analysis::Profile::from_json(j), Catch::Contains("synchronisation.at[0].wake_s"));
}

TEST_CASE("the synchronisation measured on this machine: a start curve and wake-ups per worker count",
          "[unit][analysis]") {
  const auto m = analysis::measure_sync({2, 8}, 3);
  REQUIRE(m.at.size() == 2);
  for (const auto& c : m.at) {
    INFO("P = " << c.threads);
    REQUIRE(c.start_s.size() == static_cast<std::size_t>(analysis::SyncCosts::kStartPoints));
    CHECK(c.start_s.front() == 0);
    CHECK(std::is_sorted(c.start_s.begin(), c.start_s.end()));
    CHECK(c.wake_s >= 0);
    CHECK(c.wake_s < 1);  // a wait is a condition variable's, not its 10 ms safety timeout many times over
  }
  CHECK_THROWS_AS(analysis::measure_sync({8, 4}), std::invalid_argument);
}

TEST_CASE("a per-pixel cost image prices every rect by its pixels and reproduces a hand-computed schedule",
          "[unit][analysis]") {
  // a 4x4 image in 2x2 tiles costing 4, 1, 1 and 1 ms, each task 0.5 ms more
  std::vector<double> s(16);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) s[static_cast<std::size_t>(y) * 4 + x] = (x < 2 && y < 2 ? 4e-3 : 1e-3) / 4;
  const auto p = analysis::profile_from_costs(4, 4, s, 5e-4);
  CHECK(p.kind == analysis::ModelKind::additive);
  CHECK(p.predict_s(Rect{0, 0, 2, 2}) == Approx(4e-3));
  CHECK(p.predict_s(Rect{1, 1, 3, 2}) == Approx(1.25e-3));  // a rect across tiles: its pixels
  const auto tiles = sched::make_tiles(4, 4, sched::TileSpec::by_count(2, 2));
  // fifo on 2 workers: w0 takes the 4.5 ms tile; w1 the other three, 1.5 ms each: 4.5 ms
  auto fifo = policies::builtin_registry().create("fifo");
  CHECK(analysis::frame_metrics(analysis::simulate(*fifo, p, tiles, 2)).makespan_s == Approx(4.5e-3));
  // static on 2 workers: w0 the first two tiles (4.5 + 1.5), w1 the last two (3): 6 ms
  auto stat = policies::builtin_registry().create("static");
  CHECK(analysis::frame_metrics(analysis::simulate(*stat, p, tiles, 2)).makespan_s == Approx(6e-3));
  // refused, naming the pixel or the size
  s[6] = std::nan("");
  CHECK_THROWS_WITH(analysis::profile_from_costs(4, 4, s, 0), Catch::Contains("pixel (2, 1)"));
  s[6] = -1;
  CHECK_THROWS_WITH(analysis::profile_from_costs(4, 4, s, 0), Catch::Contains("pixel (2, 1)"));
  CHECK_THROWS_WITH(analysis::profile_from_costs(4, 3, s, 0), Catch::Contains("16 values for 4x3"));
  CHECK_THROWS_WITH(analysis::profile_from_costs(4, 4, std::vector<double>(16, 0.0), 0),
                    Catch::Contains("every pixel costs 0"));
  CHECK_THROWS_WITH(analysis::profile_from_costs(4096, 4096, {}, 0), Catch::Contains("2048 x 2048"));
}

TEST_CASE("a frame's trace becomes a cost image: each task's time spread by the weights of its pixels",
          "[unit][analysis]") {
  sched::Trace t;
  t.threads = 2;
  // a 4x2 image: the left 2x2 in 6 ms, the right 2x2 in 2 ms; pixel weights 1, 2 / 0, 3 on the left
  t.tasks.push_back({.id = 0,
                     .worker = 0,
                     .rect = {0, 0, 2, 2},
                     .assigned = {0, 0, 2, 2},
                     .start_s = 1e-3,
                     .end_s = 7e-3,
                     .counters = {},
                     .ok = true});
  t.tasks.push_back({.id = 1,
                     .worker = 1,
                     .rect = {2, 0, 4, 2},
                     .assigned = {2, 0, 4, 2},
                     .start_s = 0,
                     .end_s = 2e-3,
                     .counters = {},
                     .ok = true});
  const std::vector<double> w = {1, 2, 0, 0, 0, 3, 0, 0};  // the right half weighs nothing: spread evenly
  const auto c = analysis::cost_image_from_trace(t, 4, 2, w);
  const std::vector<double> expected = {1e-3, 2e-3, 0.5e-3, 0.5e-3, 0, 3e-3, 0.5e-3, 0.5e-3};
  for (std::size_t i = 0; i < c.size(); ++i) CHECK(c[i] == Approx(expected[i]).margin(1e-15));
  // no weights: every task spread evenly; and read back, each task's rect costs its time
  const auto even = analysis::cost_image_from_trace(t, 4, 2);
  CHECK(even[0] == Approx(1.5e-3));
  const auto p = analysis::profile_from_costs(4, 2, c, 0);
  CHECK(p.predict_s(Rect{0, 0, 2, 2}) == Approx(6e-3));
  CHECK(p.predict_s(Rect{2, 0, 4, 2}) == Approx(2e-3));
  CHECK_THROWS_AS(analysis::cost_image_from_trace(t, 4, 2, std::vector<double>(3, 1.0)), parz::UsageError);
  CHECK_THROWS_AS(analysis::cost_image_from_trace(t, 0, 2), parz::UsageError);
}

TEST_CASE("a point margin fitted to counts cannot price thin bands over a bound", "[unit][analysis]") {
  // The renderer's time is c + k * (its estimates inside the rect), but the points it counts
  // reach 3 px beyond the rect (another footprint than its estimates'). Fitted to the counts
  // alone, the margin grows to about 3 px and prices a 1-row band as a 7-row rect; with the
  // probes, no band may be priced over 1.25 times its cost (the p90 goal's bound).
  const int w = 96, h = 80;
  const double c = 3e-6, k = 2e-8;
  std::vector<double> d(static_cast<std::size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      d[static_cast<std::size_t>(y) * w + x] =
          (x > 30 && x < 70 && y > 20 && y < 60) ? 30.0 + (x * y) % 7 : double((x + y) % 3);
  auto cost = [&](const Rect& r) { return c + k * field_sum(d, w, h, r); };
  auto counted = [&](const Rect& r) { return field_sum(d, w, h, r, 3); };
  const auto p = hand_profile(w, h, d, cost, counted);
  auto j = p.to_json();
  j.erase("probes");
  const auto unbounded = analysis::Profile::from_json(j);  // the margin from the counts alone
  INFO("counted margin " << unbounded.margin << ", chosen model " << analysis::model_name(p.kind) << " margin "
                         << p.margin);
  REQUIRE(unbounded.margin > 2);
  double worst_unbounded = 0, worst = 0;
  for (const auto& t : sched::make_tiles(w, h, sched::TileSpec::by_count(6, 5)))
    for (int y = t.y0; y < t.y1; ++y) {
      const Rect band = t.rows(y, y + 1);
      worst_unbounded = std::max(worst_unbounded, unbounded.predict_s(band) / cost(band));
      worst = std::max(worst, p.predict_s(band) / cost(band));
    }
  INFO("worst band priced at " << worst << "x its cost; from the counts alone " << worst_unbounded << "x");
  CHECK(worst_unbounded > 1.25);  // the failure this guards against is there to be had
  CHECK(worst <= 1.25);
  CHECK(p.chosen()->score <= 1);
}

TEST_CASE("a profile measures whether a renderer's bands share their task's set-up", "[unit][analysis]") {
  for (const bool share : {false, true}) {
    SetupRenderer r(share);
    analysis::ProfileOptions o;
    o.sizes = {16, 32, 64};
    // each rect keeps its fastest of 3 passes: the spins are timed, and one pass under the
    // thread sanitizer with another test beside it was preempted enough to fail either side
    o.repeat = 3;
    const auto p = analysis::measure_profile(r, 128, 128, o);
    INFO("renderer shares: " << share << "; whole " << p.band_check.whole_s << " s, banded " << p.band_check.banded_s
                             << " s, separate " << p.band_check.separate_s << " s");
    CHECK(p.shared_bands == share);
    CHECK(p.band_check.tiles == 4);  // the largest grid (64 px) has 4 tiles, all taken
    // a 32x32 tile in 4-row bands: the task's price, or 8 rects' prices
    const Rect tile{0, 0, 32, 32};
    double bands = 0;
    for (int y = 0; y < 32; y += 4) bands += p.predict_band_s(tile, y, y + 4);
    // shared: the bands add up to the tile, plus the measured repeated rows per band, plus
    // where the fitted per-size models (timed, so noisy) make a longer prefix cheaper than a
    // shorter one (a band then costs 0, not less): well under twice the tile, against about
    // 8 times for separate bands, whose set-up is 90% of a tile's time. The separate side is
    // asserted at 2x, the shared side's bound: the spins are timed, and under the thread
    // sanitizer on a loaded host preemption inflated the fitted tile price 2.3x, so that 7.4x
    // measured as 2.8x (CI, 2026-12-15).
    if (share) CHECK(bands < 2 * p.predict_s(tile));
    if (share) CHECK(bands >= p.predict_s(tile) * (1 - 1e-9));
    else CHECK(bands > 2 * p.predict_s(tile));
    CHECK(analysis::Profile::from_json(p.to_json()).shared_bands == share);
  }
}

TEST_CASE("simulator: the same seed gives the same schedule", "[invariant][analysis]") {
  const auto profile = linear_profile(128, 96, 2e-6, 3e-8);
  const auto tiles = sched::make_tiles(128, 96, sched::TileSpec::by_count(8, 8));
  for (const auto& spec : policy_specs()) {
    auto a = policies::builtin_registry().create(spec), b = policies::builtin_registry().create(spec);
    const auto ta = analysis::simulate(*a, profile, tiles, 5), tb = analysis::simulate(*b, profile, tiles, 5);
    INFO("policy " << spec);
    REQUIRE(ta.tasks.size() == tb.tasks.size());
    for (std::size_t i = 0; i < ta.tasks.size(); ++i) {
      CHECK(ta.tasks[i].worker == tb.tasks[i].worker);
      CHECK(ta.tasks[i].rect == tb.tasks[i].rect);
      CHECK(ta.tasks[i].start_s == tb.tasks[i].start_s);
    }
    CHECK(ta.events.size() == tb.events.size());
  }
}

TEST_CASE("simulator: jitter moves each band's price within its bound, reproducibly for a seed",
          "[invariant][analysis]") {
  const auto profile = linear_profile(128, 96, 2e-6, 3e-8);
  const auto tiles = sched::make_tiles(128, 96, sched::TileSpec::by_count(8, 8));
  auto fifo = policies::builtin_registry().create("fifo");
  const auto exact = analysis::simulate(*fifo, profile, tiles, 1);
  const double total = sum_costs(profile, exact);
  REQUIRE(exact.tasks.back().end_s == Approx(total).epsilon(1e-12));  // P = 1: the sum of the prices
  analysis::SimOptions o;
  o.jitter = 0.05;
  std::vector<double> makespans;
  for (std::uint64_t seed : {1, 1, 2}) {
    o.seed = seed;
    const auto t = analysis::simulate(*fifo, profile, tiles, 1, o);
    REQUIRE(t.tasks.size() == exact.tasks.size());
    for (std::size_t i = 0; i < t.tasks.size(); ++i) {  // one band per task: its price moves by at most 5%
      const double d = t.tasks[i].end_s - t.tasks[i].start_s;
      const double e = exact.tasks[i].end_s - exact.tasks[i].start_s - profile.task_overhead_s;
      CHECK(d >= 0.95 * e - 1e-15);
      CHECK(d <= 1.05 * e + profile.task_overhead_s + 1e-15);
    }
    makespans.push_back(t.tasks.back().end_s);
  }
  CHECK(makespans[0] == makespans[1]);  // the same seed: the same noise
  CHECK(makespans[0] != makespans[2]);
  CHECK(makespans[0] != exact.tasks.back().end_s);
  o.jitter = 1.0;
  CHECK_THROWS_AS(analysis::simulate(*fifo, profile, tiles, 1, o), std::invalid_argument);
  // without jitter the victim choice of the stealing model is the seed's alone, as before
  auto ws = policies::builtin_registry().create("work-stealing");
  analysis::SimOptions plain, zero;
  zero.jitter = 0;
  const auto a = analysis::simulate(*ws, profile, tiles, 4, plain),
             b = analysis::simulate(*ws, profile, tiles, 4, zero);
  REQUIRE(a.tasks.size() == b.tasks.size());
  for (std::size_t i = 0; i < a.tasks.size(); ++i) CHECK(a.tasks[i].worker == b.tasks[i].worker);
}

namespace {
/// Waits for a condition nobody will ever make true.
class Stuck final : public sched::Policy {
 public:
  std::string name() const override { return "stuck"; }
  void run(sched::FrameContext& ctx) override {
    std::mutex mu;
    ctx.run_workers([&](int) {
      std::unique_lock l(mu);
      ctx.wait(l, [] { return false; });
    });
  }
};
}  // namespace

namespace {
/// Hands out tiles in order, spending 20 ms of host time before its workers start (a slow
/// planner) or after they end (slow bookkeeping).
class Sleeper final : public sched::Policy {
 public:
  explicit Sleeper(bool before) : before_(before) {}
  std::string name() const override { return before_ ? "slow-planner" : "slow-bookkeeper"; }
  void run(sched::FrameContext& ctx) override {
    if (before_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::atomic<std::size_t> next{0};
    ctx.run_workers([&](int w) {
      for (std::size_t i; (i = next.fetch_add(1)) < ctx.tiles().size();) ctx.run_task(w, ctx.tiles()[i]);
    });
    if (!before_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }

 private:
  bool before_;
};

/// A Sleeper(before) simulated and emulated (clock 5 times slow) on 2 workers, and fifo simulated
/// on the same frame, for comparison.
struct SleeperRuns {
  sched::Trace simulated, fifo, emulated;
};
SleeperRuns sleeper_runs(bool before) {
  const auto profile = linear_profile(32, 32, 1e-6, 1e-8);
  const auto tiles = sched::make_tiles(32, 32, sched::TileSpec::by_count(2, 2));
  Sleeper simulated(before), emulated(before);
  auto fifo = policies::builtin_registry().create("fifo");
  return {analysis::simulate(simulated, profile, tiles, 2), analysis::simulate(*fifo, profile, tiles, 2),
          analysis::emulate(emulated, profile, tiles, 2, 5)};
}
}  // namespace

TEST_CASE("simulator: a policy's set-up before its workers start is measured on the host, not charged",
          "[unit][analysis]") {
  const auto [t, f, e] = sleeper_runs(true);
  CHECK(t.setup_host_s >= 0.020);  // the sleep, at least
  CHECK(t.work_begin_s == 0.0);    // virtual time starts the workers at 0 all the same
  CHECK(f.setup_host_s < t.setup_host_s);
  CHECK(f.tasks.size() == t.tasks.size());
  // emulated: the trace is in model seconds (host / scale), the set-up is given in host seconds
  CHECK(e.setup_host_s >= 0.020);
  CHECK(e.setup_host_s == Approx(e.prepare_s * 5));
}

TEST_CASE("simulator and executor: what a policy does after its workers end is measured on the host",
          "[unit][analysis]") {
  const auto [t, f, e] = sleeper_runs(false);
  CHECK(t.teardown_host_s >= 0.020);  // the sleep, at least
  CHECK(t.setup_host_s < 0.020);      // and not before the workers
  CHECK(f.teardown_host_s < t.teardown_host_s);
  // emulated: the trace's clock runs 5 times slow, the teardown is given in host seconds
  CHECK(e.teardown_host_s >= 0.020);
  CHECK(e.teardown_host_s == Approx((e.frame_s - e.work_end_s) * 5));
}

TEST_CASE("simulator: a policy that deadlocks is reported, not hung", "[unit][analysis]") {
  const auto profile = linear_profile(32, 32, 1e-6, 1e-8);
  const auto tiles = sched::make_tiles(32, 32, sched::TileSpec::by_count(2, 2));
  Stuck stuck;
  CHECK_THROWS_WITH(analysis::simulate(stuck, profile, tiles, 4), Catch::Contains("deadlocked"));
}

TEST_CASE("simulator: the work-stealing model against the real policy on a sleeping renderer",
          "[analysis][emulation]") {
  // Real threads sleeping for the modelled costs (x20, so sleep overshoot is small) against
  // the virtual-time run of the same policy object, P = 1..8. Every pair is printed. A real
  // run can only be slowed by the host (late wake-ups, a busy core), so it is the best of
  // three; the median difference over P must be under 15%. Under a sanitizer the real run's
  // timing means nothing (TBB's threads start and steal many times slower) and only the
  // structure is checked, as the printed line says.
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
  constexpr bool kTimingMeaningful = false;
#else
  constexpr bool kTimingMeaningful = true;
#endif
  const auto profile = linear_profile(128, 96, 2e-5, 3e-7);
  const auto tiles = sched::make_tiles(128, 96, sched::TileSpec::by_count(8, 6));
  const double scale = 20;
  std::vector<double> diffs;
  for (int threads = 1; threads <= 8; ++threads) {
    auto policy = policies::builtin_registry().create("work-stealing");
    const auto sim = analysis::simulate(*policy, profile, tiles, threads);
    const double ms = sim.work_end_s - sim.work_begin_s;
    double mr = -1;
    std::uint64_t real_steals = 0;
    sched::Executor ex(threads);
    ex.set_clock_scale(scale);  // the trace reads in model seconds
    for (int round = 0; round < 3; ++round) {
      analysis::EmulatedRenderer renderer(profile, scale);
      auto real = ex.run(*policy, renderer, tiles);
      INFO("threads " << threads);
      REQUIRE(test::check_trace(real, 128, 96) == "");
      const double m = real.work_end_s - real.work_begin_s;
      if (mr < 0 || m < mr) mr = m;
      real_steals = std::max<std::uint64_t>(real_steals, analysis::frame_metrics(real).steals);
    }
    const auto sm = analysis::frame_metrics(sim);
    std::printf(
        "work-stealing P=%d: simulated %.3f ms (%llu steals), emulated best of 3 %.3f ms (%+.1f%%, %llu steals)\n",
        threads, 1e3 * ms, static_cast<unsigned long long>(sm.steals), 1e3 * mr, 100 * (ms - mr) / mr,
        static_cast<unsigned long long>(real_steals));
    CHECK((sm.steals > 0) == (threads > 1));  // the model steals exactly when there is someone to steal
    diffs.push_back(std::abs(ms - mr) / mr);
  }
  if (kTimingMeaningful) {
    CHECK(analysis::quantile(diffs, 0.5) < 0.15);
  } else {
    std::printf("work-stealing model: timing comparison reported, not asserted, under a sanitizer\n");
  }
}

TEST_CASE("emulation meets a learning policy as a simulated single frame does: the same plan", "[unit][analysis]") {
  // previous-frame plans its pieces before the frame from what it knows; the emulation's
  // warm-up frame must not teach it the measured frame's costs (it did: fuel's emulated runs
  // were 8-34% faster than simulated). Both must cut the same rects. Here a task's cost is
  // almost all set-up, while the point estimates make the hot corner look 10 times costlier:
  // a plan from the estimates cuts the hot tiles, one from measured times would not.
  const auto profile = linear_profile(128, 96, 1e-3, 1e-9);
  const auto tiles = sched::make_tiles(128, 96, sched::TileSpec::by_count(8, 6));
  for (int threads : {16, 32}) {
    auto a = policies::builtin_registry().create("previous-frame");
    auto b = policies::builtin_registry().create("previous-frame");
    const auto sim = analysis::simulate(*a, profile, tiles, threads);
    const auto emu = analysis::emulate(*b, profile, tiles, threads, 5);
    auto rects = [](const sched::Trace& t) {
      std::vector<std::array<int, 4>> v;
      for (const auto& task : t.tasks)
        v.push_back({task.assigned.x0, task.assigned.y0, task.assigned.x1, task.assigned.y1});
      std::sort(v.begin(), v.end());
      return v;
    };
    INFO("threads " << threads << ": simulated " << sim.tasks.size() << " tasks, emulated " << emu.tasks.size());
    CHECK(sim.tasks.size() > tiles.size());  // it does cut at these worker counts
    CHECK(rects(sim) == rects(emu));
  }
}

TEST_CASE("previous-frame: the next frame is cut and ordered by this frame's measured tile times", "[unit][analysis]") {
  // a hot spot in one corner: at 8 workers on 4x4 tiles one tile holds far more than 1/8
  const auto profile = linear_profile(128, 96, 2e-6, 3e-8);
  const auto tiles = sched::make_tiles(128, 96, sched::TileSpec::by_count(4, 4));
  const auto& reg = policies::builtin_registry();
  auto policy = reg.create("previous-frame:max_share=0.5,min_rows=2");
  const auto first = analysis::simulate(*policy, profile, tiles, 8);
  const auto second = analysis::simulate(*policy, profile, tiles, 8);
  REQUIRE(test::check_trace(first, 128, 96) == "");
  REQUIRE(test::check_trace(second, 128, 96) == "");
  const auto m1 = analysis::frame_metrics(first), m2 = analysis::frame_metrics(second);
  CHECK(second.tasks.size() > tiles.size());  // the hot tiles were cut into pieces
  // measured costs price the hot tiles at least as well as the point estimates did
  CHECK(m2.makespan_s <= m1.makespan_s * (1 + 1e-9));
  auto lpt = reg.create("priority-points");
  const auto m_lpt = analysis::frame_metrics(analysis::simulate(*lpt, profile, tiles, 8));
  CHECK(m2.makespan_s < m_lpt.makespan_s);  // whole tiles cannot beat the hot tile's length
  CHECK(m2.makespan_over_lb < 1.25);
  // a different tiling: the history does not apply, the estimates are used, nothing breaks
  const auto other = sched::make_tiles(128, 96, sched::TileSpec::by_count(8, 6));
  CHECK(test::check_trace(analysis::simulate(*policy, profile, other, 8), 128, 96) == "");
}

TEST_CASE("previous-frame: where the camera moved, this frame's estimates move the prices; one worker cuts nothing",
          "[unit][analysis]") {
  const auto before = linear_profile(128, 96, 2e-6, 3e-8);                   // hot top-left
  const auto after = linear_profile(128, 96, 2e-6, 3e-8, {4, 8, 16}, true);  // hot bottom-right
  const auto tiles = sched::make_tiles(128, 96, sched::TileSpec::by_count(4, 4));
  auto policy = policies::builtin_registry().create("previous-frame");
  analysis::simulate(*policy, before, tiles, 8);
  const auto moved = analysis::simulate(*policy, after, tiles, 8);
  REQUIRE(test::check_trace(moved, 128, 96) == "");
  auto tasks_in = [&](const sched::Rect& t) {
    int n = 0;
    for (const auto& task : moved.tasks)
      n += task.rect.x0 >= t.x0 && task.rect.x1 <= t.x1 && task.rect.y0 >= t.y0 && task.rect.y1 <= t.y1;
    return n;
  };
  CHECK(tasks_in(tiles.back()) > 1);    // the tile hot now is cut,
  CHECK(tasks_in(tiles.front()) == 1);  // the one hot before is not
  // as good as a fresh object that sees only this frame's estimates (which are exact here)
  auto fresh = policies::builtin_registry().create("previous-frame");
  const auto m_fresh = analysis::frame_metrics(analysis::simulate(*fresh, after, tiles, 8));
  CHECK(analysis::frame_metrics(moved).makespan_s <= m_fresh.makespan_s * 1.02);
  // one worker: a cut only repeats set-up, so the plan keeps whole tiles
  auto single = policies::builtin_registry().create("previous-frame");
  analysis::simulate(*single, after, tiles, 1);
  CHECK(analysis::simulate(*single, after, tiles, 1).tasks.size() == tiles.size());
}

TEST_CASE("rank level: plans over ranks simulated with the policies inside each rank",
          "[unit][analysis][distributed]") {
  const auto profile = linear_profile(96, 80, 2e-6, 3e-8);
  const auto tiles = sched::make_tiles(96, 80, sched::TileSpec::by_count(8, 5));
  const auto& strategies = dist::builtin_strategies();
  std::vector<double> est;
  for (const auto& t : tiles) est.push_back(profile.predict_s(t));
  auto fifo = [] { return policies::builtin_registry().create("fifo"); };
  // one rank, static: the rank simulator is the simulator
  {
    auto p = fifo();
    const auto one = analysis::simulate(*p, profile, tiles, 3);
    const auto r1 =
        analysis::simulate_ranks(fifo, strategies.resolve("static").plan(tiles, est, 1), profile, tiles, 1, 3);
    CHECK(r1.makespan_s == Approx(one.work_end_s - one.work_begin_s).epsilon(1e-12));
    CHECK(r1.messages == 0);
  }
  for (const char* st : {"static", "dynamic:batch=3", "cost-lpt"})
    for (int r : {2, 3, 5}) {
      INFO(st << " ranks " << r);
      const auto plan = strategies.resolve(st).plan(tiles, est, r);
      const auto res = analysis::simulate_ranks(fifo, plan, profile, tiles, r, 2);
      CHECK(test::check_trace(res.trace, 96, 80) == "");  // every pixel once, on workers 0..r*2-1
      CHECK(res.trace.threads == 2 * r);
      double work = 0;
      for (const auto& t : tiles) work += profile.predict_s(t);
      CHECK(res.makespan_s >= work / (2 * r) * (1 - 1e-9));  // no schedule beats the work spread evenly
      CHECK(res.frame_s >= res.makespan_s);                  // the gather comes after
      for (int k = 1; k < r; ++k) CHECK(res.frame_s > res.rank_end_s[static_cast<std::size_t>(k)]);
      std::uint64_t tiles_done = 0;
      for (auto n : res.rank_tiles) tiles_done += n;
      CHECK(tiles_done == tiles.size());
      // messages: 2 results per non-root rank, and for a pool a request and a reply per batch
      // taken by another rank plus one empty reply each
      std::uint64_t expect = 2 * static_cast<std::uint64_t>(r - 1);
      if (!plan.pool.empty()) {
        CHECK(res.messages > expect);
      } else {
        CHECK(res.messages == expect);
      }
    }
  // latency matters: on a slow network the remote ranks' round trips cost more and rank 0,
  // which takes from the pool without messages, renders more of it
  const auto plan = strategies.resolve("dynamic:batch=1").plan(tiles, est, 4);
  analysis::LatencyModel slow;
  slow.per_message_s = 1e-3;
  const auto fast_run = analysis::simulate_ranks(fifo, plan, profile, tiles, 4, 1);
  const auto slow_run = analysis::simulate_ranks(fifo, plan, profile, tiles, 4, 1, slow);
  CHECK(slow_run.makespan_s > fast_run.makespan_s);
  CHECK(slow_run.rank_tiles[0] > fast_run.rank_tiles[0]);
}

TEST_CASE("profile --validate warns when a tiling misses the goal, and names it", "[unit][analysis]") {
  auto result = [](const char* name, double median, double p90) {
    analysis::ValidationResult r;
    r.name = name;
    r.median_rel = median;
    r.p90_rel = p90;
    return r;
  };
  CHECK(analysis::validation_warning({result("4x4", 0.05, 0.20), result("8x8", 0.10, 0.25)}).empty());  // at the limits
  const std::string w =
      analysis::validation_warning({result("4x4", 0.05, 0.20), result("8x8", 0.14, 0.10), result("16x16", 0.02, 0.36)});
  CHECK_THAT(w, Catch::Matchers::Contains(
                    "on 2 of 3 validation tilings: 8x8 (median 14.0%, p90 10.0%), 16x16 (median 2.0%, p90 36.0%)"));
  CHECK_THAT(w, Catch::Matchers::Contains("rerun on an idle core"));
  CHECK(w.find("4x4") == std::string::npos);
}

TEST_CASE("the common bound: no simulated run beats it, one worker meets it, the row binds past the tiles",
          "[invariant][analysis]") {
  auto profile = linear_profile(128, 96, 2e-6, 3e-8);
  profile.task_overhead_s = 1e-6;
  const bool shared = GENERATE(false, true);
  profile.shared_bands = shared;
  INFO("shared_bands " << shared);
  const auto& reg = policies::builtin_registry();
  for (const auto& grid : {sched::TileSpec::by_count(4, 4), sched::TileSpec::by_count(16, 12)}) {
    const auto tiles = sched::make_tiles(128, 96, grid);
    const auto bound = analysis::common_bound(profile, tiles, 1);
    double whole = 0;  // the tiles as the simulator charges whole tasks
    for (const auto& t : tiles) whole += profile.predict_s(t) + profile.task_overhead_s;
    CHECK(bound.tiling_work_s == Approx(whole).epsilon(1e-12));
    for (const auto& spec : policy_specs())
      for (int threads : {1, 3, 16, 256}) {
        auto policy = reg.create(spec);
        const auto trace = analysis::simulate(*policy, profile, tiles, threads);
        const auto m = analysis::frame_metrics(trace);
        const auto b = analysis::at_threads(bound, threads);
        INFO(spec << ", P = " << threads << ", tiles " << grid.str());
        CHECK(m.makespan_s >= b.bound_s() * (1 - 1e-9));  // splitting only adds work
        CHECK(m.work_s >= b.tiling_work_s * (1 - 1e-9));
        if (threads == 1 && spec == "fifo") CHECK(m.makespan_s == Approx(b.tiling_work_s).epsilon(1e-9));
        nlohmann::json r = {{"makespan_s", m.makespan_s}, {"work_s", m.work_s}};
        analysis::add_common_bound(r, b);
        CHECK(r["makespan_over_common_bound"].get<double>() >= 1 - 1e-9);
        CHECK(r["redundant_work_s"].get<double>() == Approx(m.work_s - b.tiling_work_s).margin(1e-15));
      }
  }
  // 16 tiles over 256 workers: no schedule finishes before its costliest row
  const auto few = sched::make_tiles(128, 96, sched::TileSpec::by_count(4, 4));
  CHECK(std::string(analysis::common_bound(profile, few, 256).binds()) == "indivisible unit");
  CHECK(std::string(analysis::common_bound(profile, few, 2).binds()) == "work/P");
}

TEST_CASE("report: runs are grouped by scene, size, tiling and mode, each group answers who wins at each P",
          "[unit][analysis][report]") {
  // two scenes of different cost under the same policies: before, their curves were keyed by
  // the policy label alone, and one scene's numbers were drawn under the other's name
  const auto cheap = linear_profile(128, 96, 2e-6, 3e-8), dear = linear_profile(128, 96, 2e-6, 3e-7, {4, 8, 16}, true);
  const auto tiles = sched::make_tiles(128, 96, sched::TileSpec::by_count(8, 8));
  std::vector<nlohmann::json> runs;
  std::map<std::string, double> ratio;  // scene|policy|P -> makespan over the common bound
  for (const auto& [scene, prof] :
       {std::pair{std::string("cheap.json"), &cheap}, std::pair{std::string("dear.json"), &dear}})
    for (const char* spec : {"fifo", "static", "job-sharing"})
      for (int p : {1, 4, 16}) {
        auto policy = policies::builtin_registry().create(spec);
        const auto trace = analysis::simulate(*policy, *prof, tiles, p);
        auto r = analysis::frame_json(trace, analysis::frame_metrics(trace));
        r["scene"] = scene;
        r["policy"] = policy->name();
        r["params"] = "";
        r["threads"] = p;
        r["tiles"] = "8x8";
        r["mode"] = "simulated";
        r["image"] = {{"width", 128}, {"height", 96}};
        analysis::add_common_bound(r, analysis::common_bound(*prof, tiles, p));
        ratio[scene + "|" + spec + "|" + std::to_string(p)] = r["makespan_over_common_bound"].get<double>();
        runs.push_back(std::move(r));
      }
  const std::string html = analysis::html_report(runs);
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (auto at = html.find(what); at != std::string::npos; at = html.find(what, at + 1)) ++n;
    return n;
  };
  CHECK(count("<section class=\"facet\">") == 2);
  CHECK(count("class=\"winners\"") == 2);
  CHECK(count("<li>at ") == 2 * 3);               // a verdict per group and P
  CHECK(count("class=\"curves speedup\"") == 2);  // one set of curves per group, never merged
  // each group's section holds its own scene's numbers
  const auto a = html.find("scene cheap.json, image 128x96, tiles 8x8, simulated"),
             b = html.find("scene dear.json, image 128x96, tiles 8x8, simulated");
  REQUIRE(a != std::string::npos);
  REQUIRE(b != std::string::npos);
  REQUIRE(a < b);
  const std::string first = html.substr(a, b - a);
  char cell[32];
  std::snprintf(cell, sizeof cell, "%.3f", ratio["cheap.json|static|16"]);
  CHECK_THAT(first, Catch::Matchers::Contains(cell));
  // the verdict names the winner at P = 16 and what binds
  double best = 1e300;
  std::string winner;
  for (const char* spec : {"fifo", "static", "job-sharing"})
    if (ratio[std::string("dear.json|") + spec + "|16"] < best)
      best = ratio[std::string("dear.json|") + spec + "|16"], winner = spec;
  CHECK_THAT(html.substr(b), Catch::Matchers::Contains("<li>at 16 workers " + winner + " wins by"));
  CHECK_THAT(html.substr(b), Catch::Matchers::Contains(" binds</li>"));
}

TEST_CASE("report: across tilings, each policy's best run is held to the study's bound", "[unit][analysis][report]") {
  // one scene at three tilings: the study's bound at P is the least of the tilings' common
  // bounds, so that a policy's best tiling can be read against what no run of the study beats
  const auto prof = linear_profile(128, 96, 2e-6, 3e-8);
  std::vector<nlohmann::json> runs;
  std::map<int, double> study;                         // P -> least common bound
  std::map<std::pair<std::string, int>, double> best;  // (policy, P) -> least makespan
  for (const auto& spec :
       {sched::TileSpec::by_count(2, 2), sched::TileSpec::by_count(8, 8), sched::TileSpec::by_count(32, 24)}) {
    const auto tiles = sched::make_tiles(128, 96, spec);
    for (int p : {4, 64}) {
      const auto b = analysis::common_bound(prof, tiles, p);
      study[p] = study.count(p) ? std::min(study[p], b.bound_s()) : b.bound_s();
      for (const char* name : {"fifo", "static"}) {
        auto policy = policies::builtin_registry().create(name);
        const auto trace = analysis::simulate(*policy, prof, tiles, p);
        auto r = analysis::frame_json(trace, analysis::frame_metrics(trace));
        r["scene"] = "s.json", r["policy"] = name, r["params"] = "", r["threads"] = p, r["tiles"] = spec.str();
        r["mode"] = "simulated", r["image"] = {{"width", 128}, {"height", 96}};
        analysis::add_common_bound(r, b);
        const double m = r["makespan_s"].get<double>();
        auto [it, fresh] = best.try_emplace({name, p}, m);
        if (!fresh) it->second = std::min(it->second, m);
        runs.push_back(std::move(r));
      }
    }
  }
  const std::string html = analysis::html_report(runs);
  const auto at = html.find("scene s.json, image 128x96, simulated: across 3 tilings");
  REQUIRE(at != std::string::npos);
  const std::string section = html.substr(at, html.find("</section>", at) - at);
  for (const auto& [key, m] : best) {
    INFO(key.first << " at P = " << key.second);
    CHECK(m >= study[key.second] * (1 - 1e-12));  // no run below the study's bound
    char cell[32];
    std::snprintf(cell, sizeof cell, "%.3f", m / study[key.second]);
    CHECK_THAT(section, Catch::Matchers::Contains(cell));
  }
  // one tiling alone is no study
  std::vector<nlohmann::json> one(runs.begin(), runs.begin() + 4);
  CHECK_THAT(analysis::html_report(one), !Catch::Matchers::Contains("across"));
}

TEST_CASE("report: the heat map has a colour bar in microseconds per pixel, and the image beside it",
          "[unit][analysis][report]") {
  // a 4x2 image: the left 2x2 tile took 4 ms (1000 us a pixel), the right one 1 ms (250 us)
  const nlohmann::json run = {{"image", {{"width", 4}, {"height", 2}}},
                              {"makespan_s", 4e-3},
                              {"threads", 2},
                              {"tasks",
                               {{{"rect", {0, 0, 2, 2}}, {"start_s", 0.0}, {"end_s", 4e-3}, {"worker", 0}},
                                {{"rect", {2, 0, 4, 2}}, {"start_s", 0.0}, {"end_s", 1e-3}, {"worker", 1}}}}};
  const std::string svg = analysis::heatmap_svg(run);
  CHECK_THAT(svg, Catch::Contains("class=\"colourbar\""));
  // the top of the bar is the costliest pixel; the square-root scale puts 1/4 of it at half height
  CHECK_THAT(
      svg, Catch::Contains(">1000.00 us/px<") && Catch::Contains(">250.00 us/px<") && Catch::Contains(">0.00 us/px<"));
  CHECK_THAT(svg, !Catch::Contains("class=\"rendered\""));
  const std::string with_image = analysis::heatmap_svg(run, std::string("\x89PNG fake", 9));
  CHECK_THAT(with_image, Catch::Contains("class=\"rendered\"") && Catch::Contains("the rendered image on the right"));
}

TEST_CASE("report: a run record holds every key the report places runs by, and one without is named",
          "[unit][analysis][report]") {
  const auto tiles = sched::make_tiles(32, 16, sched::TileSpec::by_count(4, 2));
  std::vector<double> costs(32 * 16, 1e-6);
  const auto profile = analysis::profile_from_costs(32, 16, costs, 1e-6);
  auto fifo = policies::builtin_registry().create("fifo");
  const auto trace = analysis::simulate(*fifo, profile, tiles, 2);
  const auto rec =
      analysis::run_record(trace, *fifo, {"simulated", "costs", 32, 16, sched::TileSpec::by_count(4, 2), 8});
  for (const auto& key : analysis::report_keys()) CHECK(rec.contains(key));
  CHECK(rec["threads"] == 2);
  CHECK(rec["tiles"] == "4x2");
  CHECK(rec["image"]["width"] == 32);
  CHECK(rec["makespan_s"].get<double>() > 0);
  CHECK_THAT(analysis::html_report({rec}), !Catch::Contains("Incomplete records"));
  // a renderer's own record without the labels: drawn, and said, naming the keys
  auto bare = analysis::frame_json(trace, analysis::frame_metrics(trace));
  bare["policy"] = "fifo";
  bare["threads"] = 2;  // (a record's workers must lie within its threads: the report checks that first)
  const std::string html = analysis::html_report({rec, bare});
  CHECK_THAT(html, Catch::Contains("Incomplete records") && Catch::Contains("1 lack 'tiles'") &&
                       Catch::Contains("lack 'mode'") && Catch::Contains("lack 'image'") &&
                       !Catch::Contains("lack 'threads'"));
}

TEST_CASE("report: the Gantt charts of one group share a time axis, with a legend", "[unit][analysis][report]") {
  const auto tiles = sched::make_tiles(32, 16, sched::TileSpec::by_count(4, 2));
  const auto profile = analysis::profile_from_costs(32, 16, std::vector<double>(32 * 16, 1e-6), 1e-6);
  auto fifo = policies::builtin_registry().create("fifo");
  const analysis::RunContext c{"simulated", "costs", 32, 16, sched::TileSpec::by_count(4, 2), 8};
  const auto one = analysis::run_record(analysis::simulate(*fifo, profile, tiles, 1), *fifo, c);
  const auto four = analysis::run_record(analysis::simulate(*fifo, profile, tiles, 4), *fifo, c);
  REQUIRE(one["makespan_s"].get<double>() > 3 * four["makespan_s"].get<double>());
  analysis::ReportOptions o;
  o.gantt = {analysis::parse_run_selector("policy=fifo")};
  const std::string html = analysis::html_report({one, four}, o);
  // both charts end at the longer run's makespan
  char end[64];
  std::snprintf(end, sizeof end, ">%.3f ms</text>", 1e3 * one["makespan_s"].get<double>());
  std::size_t n = 0;
  for (auto at = html.find(end); at != std::string::npos; at = html.find(end, at + 1)) ++n;
  CHECK(n == 2);
  CHECK_THAT(html, Catch::Contains("shared by the charts of") && Catch::Contains("class=\"legend\"") &&
                       Catch::Contains(">idle</text>") && Catch::Contains(">steal</text>"));
  // drawn alone, a run's axis is its own makespan
  std::snprintf(end, sizeof end, ">%.3f ms</text>", 1e3 * four["makespan_s"].get<double>());
  CHECK_THAT(analysis::gantt_svg(four), Catch::Contains(end));
}
