// `parzsweep demo`: the evaluation a user came for, on the built-in scene (no ../shared
// needed): real runs of every policy at 1 and 2 threads checked bit for bit against the serial
// render, the same policies simulated at P = 4..256 on the frame's cost profile, and
// report.html with the charts. A failed demo leaves no directory it created.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "commands.hpp"
#include "parz/analysis/common_bound.hpp"
#include "parz/analysis/html_report.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/report.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/base/error.hpp"
#include "parz/sweep/image.hpp"
#include "parz/sweep/scene.hpp"
#include "render_job.hpp"

namespace parz::app {
namespace fs = std::filesystem;
using nlohmann::json;

int cmd_demo(const std::string& dir, const std::vector<std::string>& sets) {
  json j = sweep::default_scene_json();
  for (const auto& s : sets) sweep::apply_override(j, s);
  if (!j.contains("volume") || !j["volume"].contains("size") || !j["volume"]["size"].is_array() ||
      j["volume"]["size"].size() != 3)
    throw parz::InputError("demo: volume.size must be an array of 3 sizes, e.g. [96, 96, 96]");
  const app::RenderJob job(j, ".", "<built-in scene>");  // before the directory: a bad scene leaves nothing
  const bool fresh = !fs::exists(dir);
  fs::create_directories(dir);
  try {
    fs::create_directories(fs::path(dir) / "runs");
    std::printf(
        "parzsweep demo: the built-in scene (an off-centre cluster of Gaussian blobs, %dx%dx%d), every policy\n",
        j["volume"]["size"][0].get<int>(), j["volume"]["size"][1].get<int>(), j["volume"]["size"][2].get<int>());
    std::printf(
        "image %dx%d. 1. real runs: each policy at 1 and 2 threads, two tilings, checked against the serial "
        "render\n\n",
        job.scene().width, job.scene().height);
    sweep::write_image(job.serial(), fs::path(dir) / "serial.png");
    // makespan over the tiling's common bound (measured: its tiles once each on one thread),
    // which ranks the policies; makespan/LB divides by each run's own bound
    std::printf("%-18s %7s %6s %10s %9s %13s %10s  %s\n", "policy", "threads", "tiles", "frame ms", "mksp/CB",
                "makespan/LB", "efficiency", "bit-identical to serial");
    bool all_same = true;
    std::vector<json> runs;
    for (const auto& name : policies::builtin_registry().names())
      for (int threads : {1, 2})
        for (const char* tiles : {"4x4", "16x16"}) {
          app::RenderOptions o;
          o.policy = name;
          o.threads = threads;
          o.tiles = sched::TileSpec::parse(tiles, sched::TileSpec::Kind::count);
          const auto res = job.run(o);
          json r = res.report;
          const bool same = r["error"]["identical"].get<bool>();
          all_same = all_same && same;
          std::printf("%-18s %7d %6s %10.2f %9.3f %13.3f %10.3f  %s\n", name.c_str(), threads, tiles,
                      1e3 * r["frame_s"].get<double>(), r.value("makespan_over_common_bound", 0.0),
                      r["makespan_over_lb"].get<double>(), r["efficiency"].get<double>(), same ? "yes" : "NO");
          const std::string stem = name + "-" + std::to_string(threads) + "t-" + tiles;
          sweep::write_image(res.image, fs::path(dir) / (stem + ".png"));
          app::write_json_file(r, fs::path(dir) / "runs" / (stem + ".json"));
          if (threads == 2 && std::string(tiles) == "16x16") runs.push_back(std::move(r));
        }
    // 2. the same policy objects in virtual time on the scene's measured cost profile
    std::printf(
        "\n2. simulated: the cost profile of the frame (measured on one thread), every policy at P = 4..256, "
        "16x16 tiles\n\n");
    analysis::Profile profile = job.profile({});
    app::write_json_file(profile.to_json(), fs::path(dir) / "profile.json");
    // the demo goes on (it is a tour), but says so when its model misses the held-out goal
    // (`simulate` would refuse the profile without --accept-model-error)
    if (const std::string w = profile.model_warning(); !w.empty())
      std::printf("WARNING: %s The simulated numbers below carry that error.\n", w.c_str());
    else if (const auto* c = profile.chosen())
      std::printf("cost model: %s, chosen on held-out probes (score %.2f, within the goal)\n",
                  analysis::model_name(profile.kind), c->score);
    const auto tiles = sched::make_tiles(profile.width, profile.height, sched::TileSpec::by_count(16, 16));
    // every policy against one bound per P (the common bound: the tiling's whole tiles' work
    // over P, or its costliest row), so that the numbers rank the policies
    const auto bound = analysis::common_bound(profile, tiles, 1);
    std::printf("%-18s", "policy  (mksp/CB)");
    const std::vector<int> ps = {4, 8, 16, 32, 64, 128, 256};
    for (int p : ps) std::printf(" %7s", ("P=" + std::to_string(p)).c_str());
    std::printf("   redundant work at 256\n");
    std::string best, second;
    double best_ratio = 0, second_ratio = 0;
    for (const auto& name : policies::builtin_registry().names()) {
      std::printf("%-18s", name.c_str());
      double ratio256 = 0, redundant256 = 0;
      for (int p : ps) {
        auto policy = policies::builtin_registry().create(name);
        const auto trace = analysis::simulate(*policy, profile, tiles, p);
        json r = simulated_run(trace, *policy, "simulated", "<built-in scene>", profile,
                               sched::TileSpec::by_count(16, 16), tiles.size());
        analysis::add_common_bound(r, analysis::at_threads(bound, p));
        std::printf(" %7.3f", r["makespan_over_common_bound"].get<double>());
        if (p == 256) {
          ratio256 = r["makespan_over_common_bound"].get<double>();
          redundant256 = r["redundant_work_s"].get<double>() / bound.tiling_work_s;
        }
        app::write_json_file(r, fs::path(dir) / "runs" / (name + "-sim-" + std::to_string(p) + ".json"));
        runs.push_back(std::move(r));
      }
      std::printf("   %+.1f%%\n", std::abs(redundant256) < 5e-4 ? 0.0 : 100 * redundant256);  // no "-0.0%"
      if (best.empty() || ratio256 < best_ratio) {
        second = best, second_ratio = best_ratio;
        best = name, best_ratio = ratio256;
      } else if (second.empty() || ratio256 < second_ratio) {
        second = name, second_ratio = ratio256;
      }
    }
    std::printf("%-18s", "bound (ms)");
    for (int p : ps) std::printf(" %7.3f", 1e3 * analysis::at_threads(bound, p).bound_s());
    std::printf("   binds at 256: %s\n", analysis::at_threads(bound, 256).binds());
    analysis::ReportOptions ro;
    ro.title = "parzsweep demo: every policy on the built-in scene";
    ro.image_png = app::read_file((fs::path(dir) / "serial.png").string(), "PNG image");
    const fs::path report = fs::path(dir) / "report.html";
    app::write_text_file(analysis::html_report(runs, ro), report.string());
    std::printf(
        "\nsummary: every real image bit-identical to the serial render: %s; at 256 simulated workers %s comes "
        "closest to the common bound (%.3fx; %s %.3fx; the %s binds)\n",
        all_same ? "yes" : "NO", best.c_str(), best_ratio, second.c_str(), second_ratio,
        std::string(analysis::at_threads(bound, 256).binds()) == "work/P" ? "work over P" : "indivisible unit");
    std::printf("images, run.json files and profile.json in %s/; the report: %s\n", dir.c_str(), report.c_str());
    if (!all_same) {
      std::fprintf(stderr, "parzsweep: internal error: a parallel image differs from the serial one\n");
      return 4;  // internal: the parallel image must equal the serial one
    }
  } catch (...) {
    std::error_code ec;
    if (fresh) fs::remove_all(dir, ec);  // a failed demo leaves no directory it created
    throw;
  }
  return 0;
}

}  // namespace parz::app
