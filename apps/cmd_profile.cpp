// `parzsweep profile`: measure a scene's cost profile on one thread, fit the cost model,
// optionally validate it on tilings it was not fitted on, and write PROFILE.json.
#include <cstdio>
#include <filesystem>

#include "commands.hpp"
#include "parz/sweep/scene.hpp"
#include "render_job.hpp"

namespace parz::app {
namespace fs = std::filesystem;

int cmd_profile(const ProfileArgs& a) {
  if (!a.out.empty()) check_output_path(a.out, {".json"});
  nlohmann::json j = read_scene_or_volume(a.scene);
  for (const auto& s : a.sets) sweep::apply_override(j, s);
  const RenderJob job(j, fs::absolute(a.scene).parent_path(), a.scene);
  analysis::ProfileOptions o;
  if (!a.sizes.empty()) o.sizes = a.sizes;
  o.repeat = a.repeat;
  o.progress = [](int done, int total) {
    std::fprintf(stderr, "profile: grid pass %d of %d done%s\n", done, total,
                 done == total ? "; timing bands against whole tiles, then the held-out probes" : "");
  };
  const analysis::Profile p = job.profile(o);
  std::printf("%s: %dx%d, calibrated on", a.scene.c_str(), p.width, p.height);
  for (const auto& c : p.calibration)
    std::printf(" %zu tiles of %d px%s", c.time_s.size(), c.size, &c == &p.calibration.back() ? "" : ",");
  std::printf(", in %.2f s on one thread\n", p.measure_s);
  std::printf("%-8s %12s %12s %14s %13s %12s %13s %10s %8s\n", "block", "per call us", "per point ns",
              "per fragment ns", "per segment ns", "empty us", "empty excess", "median err", "R^2");
  for (const auto& m : p.models)
    std::printf("%-8s %12.3f %12.2f %14.2f %13.2f %12.3f %13.3f %9.1f%% %8.4f\n",
                (std::to_string(m.size) + " px").c_str(), 1e6 * m.per_call, 1e9 * m.per_point, 1e9 * m.per_fragment,
                1e9 * m.per_segment, 1e6 * m.empty, m.empty_excess, 100 * m.fit.median_rel, m.fit.r2);
  std::printf(
      "blocks without a point: %.3f us + %.3f ns/pixel + %.3f ns/row + the size's empty excess x the finest cells' "
      "time above "
      "their median empty one; on the %zu calibration rects without a point: median %.1f%%, p90 %.1f%%\n",
      1e6 * p.empty_call, 1e9 * p.empty_per_pixel, 1e9 * p.empty_per_row, p.empty_fit.samples,
      100 * p.empty_fit.median_rel, 100 * p.empty_fit.p90_rel);
  std::printf(
      "point margin %.2f px; framework %.2f us/task; whole model on the calibration rects: "
      "median %.1f%%, p90 %.1f%%\n",
      p.margin, 1e6 * p.task_overhead_s, 100 * p.fit.median_rel, 100 * p.fit.p90_rel);
  const auto& bc = p.band_check;
  std::printf(
      "bands %s their task's set-up: %d costliest tiles in %d-row bands %.2f ms, whole %.2f ms, "
      "as separate rects %.2f ms",
      p.shared_bands ? "share" : "do not share", bc.tiles, bc.rows, 1e3 * bc.banded_s, 1e3 * bc.whole_s,
      1e3 * bc.separate_s);
  if (p.shared_bands && !p.band_repeats.empty()) {
    std::printf("; each band after a task's first costs %.3f us and repeats, in rows' worth of its work:",
                1e6 * p.band_call_s);
    for (const auto& r : p.band_repeats) std::printf(" %.2f (%d-row bands)", r.rows_repeated, r.rows);
  }
  std::printf("\n");
  if (p.sync.measured()) {
    std::printf("synchronisation (the executor, charged by the simulator):");
    for (const auto& c : p.sync.at)
      std::printf(" P=%d last worker starts +%.0f us (median +%.0f), wake %.0f us +%.1f us/waiter;", c.threads,
                  1e6 * c.start_s.back(), 1e6 * c.start_s[c.start_s.size() / 2], 1e6 * c.wake_s, 1e6 * c.wake_step_s);
    std::printf("\n");
  }
  if (!p.candidates.empty()) {
    std::printf("model chosen on %zu held-out probes (tiles of %d px, whole and in 1- and 4-row bands): %s\n",
                p.probes.size(), p.probes.front().task.width(), analysis::model_name(p.kind));
    std::printf("%-10s %8s %7s", "candidate", "margin", "score");
    for (const auto& g : p.candidates.front().groups) std::printf(" %24s", (g.name + " med/p90").c_str());
    std::printf("\n");
    for (const auto& c : p.candidates) {
      std::printf("%-10s %8.2f %7.2f", analysis::model_name(c.kind), c.margin, c.score);
      for (const auto& g : c.groups) std::printf(" %15.1f%% /%5.1f%%", 100 * g.median_rel, 100 * g.p90_rel);
      std::printf("%s\n", c.kind == p.kind ? "  <- chosen" : "");
    }
    const std::string warning = p.model_warning();
    if (!warning.empty())
      std::fprintf(stderr,
                   "parzsweep: warning: %s Simulated results on this profile carry that error; rerun on an idle core "
                   "(taskset -c 0, --repeat 5), and simulate takes it only with --accept-model-error\n",
                   warning.c_str());
  }
  nlohmann::json out = p.to_json();
  if (a.validate) {
    std::printf("\nvalidation: predicted against measured single-thread task times (tilings not fitted on)\n");
    std::printf("%-24s %6s %10s %10s %10s %12s %12s %12s %12s\n", "tiling", "tasks", "median", "p90", "max",
                "work median", "work p90", "measured ms", "predicted ms");
    nlohmann::json v = nlohmann::json::array();
    const auto results = job.validate(p);
    for (const auto& r : results) {
      std::printf("%-24s %6zu %9.1f%% %9.1f%% %9.1f%% %11.1f%% %11.1f%% %12.2f %12.2f\n", r.name.c_str(), r.tasks,
                  100 * r.median_rel, 100 * r.p90_rel, 100 * r.max_rel, 100 * r.work_median_rel, 100 * r.work_p90_rel,
                  1e3 * r.measured_total_s, 1e3 * r.predicted_total_s);
      nlohmann::json per_task = nlohmann::json::array();
      for (std::size_t i = 0; i < r.rects.size(); ++i)
        per_task.push_back(
            {r.rects[i].x0, r.rects[i].y0, r.rects[i].x1, r.rects[i].y1, r.measured_s[i], r.predicted_s[i]});
      v.push_back({{"tiling", r.name},
                   {"tasks", r.tasks},
                   {"median_rel_err", r.median_rel},
                   {"p90_rel_err", r.p90_rel},
                   {"max_rel_err", r.max_rel},
                   {"work_median_rel_err", r.work_median_rel},
                   {"work_p90_rel_err", r.work_p90_rel},
                   {"measured_s", r.measured_total_s},
                   {"predicted_s", r.predicted_total_s},
                   {"per_task", per_task}});
    }
    out["validation"] = v;
    const std::string warning = analysis::validation_warning(results);
    if (!warning.empty()) {
      std::fprintf(stderr, "parzsweep: warning: %s\n", warning.c_str());
      out["validation_warning"] = warning;
    }
  }
  if (!a.out.empty()) {
    write_json_file(out, a.out);
    std::printf("wrote %s\n", a.out.c_str());
  }
  return 0;
}

}  // namespace parz::app
