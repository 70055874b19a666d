// bench/scheduling: framework and policy costs, printed as JSON lines (one per measurement).
//   overhead      per-task cost of each policy with an empty renderer (ns per task)
//   parallel_for  framework frame time over a hand-written tbb::parallel_for on the same tiles
//   skewed        one tile holds 90% of the work, renderer sleeps: makespan / lower bound
// Nothing is asserted; measure side by side in one run (the machine is shared and noisy).
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <thread>

#include "parz/analysis/metrics.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "support/synthetic.hpp"

using namespace parz;
using json = nlohmann::json;

namespace {

class EmptyRenderer final : public sched::TileRenderer {
 public:
  sched::Counters render(const sched::Rect&) override { return {}; }
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
void emit(json j) {
  j["bench"] = "scheduling";
  std::printf("%s\n", j.dump().c_str());
  std::fflush(stdout);
}

void bench_overhead(const std::vector<std::string>& specs, const std::vector<int>& threads, int rounds) {
  const auto tiles = sched::make_tiles(256, 256, sched::TileSpec::by_size(4, 4));  // 4096 tiles
  EmptyRenderer r;
  for (int n : threads) {
    sched::Executor ex(n);
    for (const auto& spec : specs) {
      auto policy = policies::builtin_registry().create(spec);
      std::vector<double> frame;
      for (int i = 0; i < rounds; ++i) frame.push_back(ex.run(*policy, r, tiles).frame_s);
      const double med = median(frame);
      emit({{"case", "overhead"},
            {"policy", spec},
            {"threads", n},
            {"tasks", tiles.size()},
            {"rounds", rounds},
            {"frame_s_median", med},
            {"frame_s_min", *std::min_element(frame.begin(), frame.end())},
            {"ns_per_task", med * 1e9 / static_cast<double>(tiles.size())},
            {"worker_ns_per_task", med * 1e9 * n / static_cast<double>(tiles.size())}});
    }
  }
}

void bench_parallel_for(const std::vector<std::string>& specs, const std::vector<int>& threads, int rounds) {
  const auto tiles = sched::make_tiles(256, 256, sched::TileSpec::by_size(8, 8));  // 1024 tiles
  test::SyntheticRenderer r(256, 256, test::CostShape::uniform, 1);                // ~64 spin units per tile
  for (int n : threads) {
    for (const auto& spec : specs) {
      std::vector<double> ours, tbb_pf;
      {
        sched::Executor ex(n);
        auto policy = policies::builtin_registry().create(spec);
        for (int i = 0; i < rounds; ++i) {  // alternate the two so drift hits both alike
          ours.push_back(ex.run(*policy, r, tiles).frame_s);
          tbb::task_arena arena(n);
          const auto t0 = std::chrono::steady_clock::now();
          arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tiles.size(), 1),
                              [&](const tbb::blocked_range<std::size_t>& br) {
                                for (std::size_t t = br.begin(); t != br.end(); ++t) r.render(tiles[t]);
                              });
          });
          tbb_pf.push_back(seconds_since(t0));
        }
      }
      emit({{"case", "parallel_for"},
            {"policy", spec},
            {"threads", n},
            {"tasks", tiles.size()},
            {"rounds", rounds},
            {"framework_s_median", median(ours)},
            {"parallel_for_s_median", median(tbb_pf)},
            {"ratio", median(ours) / median(tbb_pf)}});
    }
  }
}

void bench_skewed(const std::vector<std::string>& specs, const std::vector<int>& threads, int rounds) {
  const int w = 256, h = 256;
  const auto tiles = sched::make_tiles(w, h, sched::TileSpec::by_count(4, 4));
  const sched::Rect hot = tiles[5];
  test::SyntheticRenderer r(w, h, test::CostShape::skewed, 3, hot);
  const double total_units = r.total_cost();
  const double target_work_s = 0.32;
  const double ns_per_unit = target_work_s * 1e9 / total_units;
  r.set_sleep_ns_per_unit(ns_per_unit);
  // The finest unit any policy here can schedule: one row of the hot tile.
  const double hot_row_units = r.estimate_costs(std::vector<sched::Rect>{hot.rows(hot.y0, hot.y0 + 1)})[0];
  const double unit_s = hot_row_units * ns_per_unit * 1e-9;
  for (int n : threads) {
    sched::Executor ex(n);
    const double lb = std::max(target_work_s / n, unit_s);
    for (const auto& spec : specs) {
      auto policy = policies::builtin_registry().create(spec);
      std::vector<double> ratio, ideal, eff;
      analysis::FrameMetrics last;
      for (int i = 0; i < rounds; ++i) {
        const auto trace = ex.run(*policy, r, tiles);
        // Common lower bound for every policy: measured work / P or one row of the hot tile
        // (the finest unit any policy here schedules), whichever is larger. Measured work
        // includes sleep overshoot; the ideal bound uses the requested sleep only.
        last = analysis::frame_metrics(trace, unit_s);
        ratio.push_back(last.makespan_over_lb);
        ideal.push_back(last.makespan_s / lb);
        eff.push_back(last.efficiency);
      }
      emit({{"case", "skewed"},
            {"policy", spec},
            {"threads", n},
            {"rounds", rounds},
            {"work_s_ideal", target_work_s},
            {"work_s_measured", last.work_s},
            {"lower_bound_s_ideal", lb},
            {"lower_bound_s", last.lower_bound_s},
            {"makespan_over_lb_median", median(ratio)},
            {"makespan_over_lb_min", *std::min_element(ratio.begin(), ratio.end())},
            {"makespan_over_ideal_lb_median", median(ideal)},
            {"efficiency_median", median(eff)},
            {"tasks", last.tasks},
            {"splits", last.splits},
            {"steals", last.steals},
            {"shares", last.shares}});
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Scheduling benchmarks: per-task overhead, framework vs tbb::parallel_for, skewed makespan.\n"
      "Prints one JSON line per measurement."};
  std::vector<std::string> specs;
  std::vector<int> threads;
  int rounds = 7;
  std::string which = "all";
  app.add_option("--policy", specs,
                 "policy spec(s), NAME[:k=v,...]; default: every registered policy plus split-happy settings");
  app.add_option("--threads", threads, "thread counts (default: 1 2 for overhead and parallel_for, 8 16 for skewed)");
  app.add_option("--rounds", rounds, "frames per measurement")->check(CLI::Range(1, 1000));
  app.add_option("--case", which, "overhead, parallel_for, skewed or all")
      ->check(CLI::IsMember({"overhead", "parallel_for", "skewed", "all"}));
  CLI11_PARSE(app, argc, argv);
  try {
    for (const auto& s : specs) policies::builtin_registry().create(s);  // fail early on a typo
    if (specs.empty()) {
      specs = policies::builtin_registry().names();
      specs.push_back("timestamp-resplit:min_rows=1,band_rows=1");
      specs.push_back("job-sharing:min_rows=1,band_rows=1");
    }
    const std::vector<int> small = threads.empty() ? std::vector<int>{1, 2} : threads;
    const std::vector<int> large = threads.empty() ? std::vector<int>{8, 16} : threads;
    if (which == "overhead" || which == "all") bench_overhead(specs, small, rounds);
    if (which == "parallel_for" || which == "all") bench_parallel_for(specs, small, rounds);
    if (which == "skewed" || which == "all") bench_skewed(specs, large, std::max(1, rounds / 2));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_scheduling: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
