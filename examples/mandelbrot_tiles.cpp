// Another tile renderer evaluated with parzsweep's policies and analysis module, through the
// installed package alone (no kernel): a Mandelbrot image whose cost is very uneven across
// tiles. It runs every policy for real on 2 threads, measures the renderer's cost profile,
// simulates every policy at 1..256 workers, prints the per-policy table and writes
// mandelbrot-report.html (table, Gantt charts, tile-cost heat map, speedup curves).
#include <cstdio>
#include <vector>

#include "parz/analysis/html_report.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/profile.hpp"
#include "parz/analysis/report.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/base/output.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "mandelbrot_renderer.hpp"

using parz_example::Mandelbrot;

nlohmann::json run_json(const parz::sched::Trace& trace, const parz::sched::Policy& policy, const char* mode, int w,
                        int h) {
  // every key the report groups and labels runs by (analysis::report_keys)
  return parz::analysis::run_record(trace, policy,
                                    {mode, "mandelbrot", w, h, parz::sched::TileSpec::by_count(8, 8), 64});
}

int main() {
  const int w = 320, h = 240;
  const auto& registry = parz::policies::builtin_registry();
  const auto tiles = parz::sched::make_tiles(w, h, parz::sched::TileSpec::by_count(8, 8));
  std::vector<nlohmann::json> runs;
  std::printf("real runs, 2 threads, 8x8 tiles\n%-20s %12s %10s %10s\n", "policy", "makespan ms", "mksp/LB",
              "efficiency");
  {
    parz::sched::Executor ex(2);
    for (const auto& name : registry.names()) {
      Mandelbrot m(w, h);
      auto policy = registry.create(name);
      const auto trace = ex.run(*policy, m, tiles);
      const auto metrics = parz::analysis::frame_metrics(trace);
      std::printf("%-20s %12.2f %10.3f %10.3f\n", name.c_str(), 1e3 * metrics.makespan_s, metrics.makespan_over_lb,
                  metrics.efficiency);
      runs.push_back(run_json(trace, *policy, "real", w, h));
    }
  }
  Mandelbrot m(w, h);
  parz::analysis::ProfileOptions po;
  po.repeat = 1;
  const auto profile = parz::analysis::measure_profile(m, w, h, po);
  std::printf("\nsimulated on the measured profile (makespan / lower bound)\n%-20s", "policy");
  for (int p = 1; p <= 256; p *= 4) std::printf(" %7s", ("P=" + std::to_string(p)).c_str());
  std::printf("\n");
  for (const auto& name : registry.names()) {
    std::printf("%-20s", name.c_str());
    for (int p = 1; p <= 256; p *= 4) {
      auto policy = registry.create(name);
      const auto trace = parz::analysis::simulate(*policy, profile, tiles, p);
      std::printf(" %7.3f", parz::analysis::frame_metrics(trace).makespan_over_lb);
      runs.push_back(run_json(trace, *policy, "simulated", w, h));
    }
    std::printf("\n");
  }
  parz::analysis::ReportOptions ro;
  ro.title = "Mandelbrot tiles under parzsweep's policies";
  // whole or absent: a full disk is an OutputError naming the file, never a truncated report
  parz::write_file_atomically("mandelbrot-report.html", parz::analysis::html_report(runs, ro));
  std::printf("\nwrote mandelbrot-report.html (%zu runs)\n", runs.size());
}
