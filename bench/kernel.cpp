// bench/kernel: the RZSweep kernel on one thread, whole image, printed as JSON lines.
//   frame      per scene x image size x view: ms per frame (median), counters, fragments
//              per second, peak fragment memory, peak RSS
//   integral   cost (ns per call) and worst relative error against a long-double reference,
//              per regime of the segment integral
//   error      (with --reference) RMSE / max abs of our image against the converged reference
//   --reference-out REF.exr --scene S --sizes N [--set K=V]... [--step H]: write the converged
//              reference of one frame as float EXR (rows over all cores), for bench/error_time
//   --compare IMAGE REFERENCE [--quantize]: the colour error of IMAGE (8-bit first, as a PNG
//              writer would store it, with --quantize) against REFERENCE
// The VTK peer (../shared/peers/vtk_render.py) is run separately on the same scene files;
// docs/kernel.md shows how to put the two side by side.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "parz/base/error.hpp"
#include "parz/sweep/integrate.hpp"
#include "parz/sweep/kernel.hpp"
#include "parz/sweep/scene.hpp"
#include "support/integral_reference.hpp"

using namespace parz;
using json = nlohmann::json;
namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}
void emit(json j) {
  j["bench"] = "kernel";
  std::printf("%s\n", j.dump().c_str());
  std::fflush(stdout);
}

/// One frame of a scene file at size x size with overrides: what bench_frames and the
/// reference writer both need (the classification timed).
struct LoadedFrame {
  sweep::Scene scene;
  sweep::Volume vol;
  sweep::TransferFunction tf;
  std::unique_ptr<sweep::Classification> cls;
  std::unique_ptr<sweep::Camera> cam;
  double classify_s = 0;
  LoadedFrame(const LoadedFrame&) = delete;  // cls refers to vol and tf
  LoadedFrame& operator=(const LoadedFrame&) = delete;
  LoadedFrame(const fs::path& path, int size, const std::vector<std::string>& sets) {
    json j = sweep::read_scene_json(path);
    sweep::apply_override(j, "image.width=" + std::to_string(size));
    sweep::apply_override(j, "image.height=" + std::to_string(size));
    for (const auto& s : sets) sweep::apply_override(j, s);
    scene = sweep::parse_scene(j, fs::absolute(path).parent_path(), path.string());
    vol = sweep::load_volume(scene);
    tf = sweep::make_transfer_function(scene, vol);
    const auto t0 = std::chrono::steady_clock::now();
    cls = std::make_unique<sweep::Classification>(vol, tf);
    classify_s = seconds_since(t0);
    const auto b = sweep::bounds(vol);
    cam = std::make_unique<sweep::Camera>(scene.camera, b[0], b[1], size, size);
  }
};

struct ViewSpec {
  std::string name;
  std::vector<std::string> set;
};

void bench_frames(const std::vector<fs::path>& scenes, const std::vector<int>& sizes,
                  const std::vector<ViewSpec>& views, int rounds, bool reference) {
  for (const auto& path : scenes) {
    for (int size : sizes)
      for (const auto& view : views) {
        const LoadedFrame fr(path, size, view.set);
        const sweep::Scene& scene = fr.scene;
        const sweep::Classification& cls = *fr.cls;
        const sweep::Camera& cam = *fr.cam;
        const double classify_s = fr.classify_s;
        std::vector<double> times;
        sweep::SweepCounters c;
        sweep::Image img(size, size);
        for (int r = 0; r <= rounds; ++r) {  // round 0 warms the workspace
          const auto t1 = std::chrono::steady_clock::now();
          const sweep::Frame frame(cls, cam, scene.render);
          c = frame.render({0, 0, size, size}, img);
          if (r > 0) times.push_back(seconds_since(t1));
        }
        const double ms = 1e3 * median(times);
        json out = {{"case", "frame"},
                    {"scene", path.filename().string()},
                    {"size", size},
                    {"view", view.name},
                    {"threads", 1},
                    {"rounds", rounds},
                    {"ms_median", ms},
                    {"ms_min", 1e3 * *std::min_element(times.begin(), times.end())},
                    {"classify_ms", 1e3 * classify_s},
                    {"points", c.points},
                    {"faces", c.faces},
                    {"fragments", c.fragments},
                    {"segments", c.segments},
                    {"early_terminated", c.early_terminated},
                    {"fragments_per_s", static_cast<double>(c.fragments) / (ms / 1e3)},
                    {"peak_fragment_mb", static_cast<double>(c.peak_pending) * 24.0 / 1048576.0},
                    {"fragment_slots_mb", static_cast<double>(c.pending_capacity) * 24.0 / 1048576.0},
                    {"whole_frame_fragments_mb", static_cast<double>(c.fragments) * 24.0 / 1048576.0},
                    {"peak_rss_mb", peak_rss_mb()}};
        if (reference) {
          sweep::Image ref(size, size);
          const auto t2 = std::chrono::steady_clock::now();
          sweep::render_reference(cls, cam, {0, 0, size, size}, ref, 1.0 / 16);
          const auto d = sweep::compare(img, ref);
          out["reference_s"] = seconds_since(t2);
          out["rmse_vs_reference"] = d.rmse;
          out["max_abs_vs_reference"] = d.max_abs;
          if (view.name == "scene")
            sweep::write_image(ref, "reference_" + path.stem().string() + "_" + std::to_string(size) + ".png");
          sweep::write_image(
              img, "parzsweep_" + path.stem().string() + "_" + std::to_string(size) + "_" + view.name + ".png");
        }
        emit(out);
      }
  }
}

/// The converged reference of one frame, rows split over the cores (render_reference is a
/// pure per-pixel function, so the split changes nothing), written as float EXR.
void write_reference(const fs::path& path, int size, const std::vector<std::string>& sets, double step,
                     const fs::path& out) {
  const LoadedFrame fr(path, size, sets);
  const sweep::Classification& cls = *fr.cls;
  const sweep::Camera& cam = *fr.cam;
  sweep::Image ref(size, size);
  const auto t0 = std::chrono::steady_clock::now();
  const int nt = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  std::atomic<int> next_row{0};
  for (int t = 0; t < nt; ++t)
    pool.emplace_back([&] {
      for (int y; (y = next_row.fetch_add(1)) < size;)
        sweep::render_reference(cls, cam, {0, y, size, y + 1}, ref, step);
    });
  for (auto& th : pool) th.join();
  sweep::write_image(ref, out);
  emit({{"case", "reference"},
        {"scene", path.filename().string()},
        {"size", size},
        {"step", step},
        {"threads", nt},
        {"seconds", seconds_since(t0)},
        {"out", out.string()}});
}

void bench_integral() {
  struct Regime {
    const char* name;
    double a_lo, a_hi, r_lo, r_hi;  // a = tau_f D, b = a * r; steep: m = a + b/2 in [a_lo, a_hi)
    bool steep = false;             // a uniform in [0, 2m], b = 2 (m - a): tau from 0 to its peak or back
  };
  const Regime regimes[] = {{"very thin, m < 1/16 (6-point Taylor quadrature)", 1e-9, 0.055, -0.2, 0.2},
                            {"thin, 1/16 <= m < 1/8 (8-point Taylor quadrature)", 0.07, 0.11, -0.1, 0.1},
                            {"1/8 <= m < 1/2 (8-point Taylor quadrature, 1 or 2 doublings)", 0.15, 0.45, -0.1, 0.1},
                            {"1/2 <= m < 1 (10-point Taylor quadrature, 3 doublings)", 0.55, 0.9, -0.1, 0.1},
                            {"steep, m < 1/16 (tau from 0 to its peak, or back)", 1e-9, 0.0625, 0, 0, true},
                            {"steep, 1/16 <= m < 1/2", 0.0625, 0.5, 0, 0, true},
                            {"steep, 1/2 <= m < 1", 0.5, 1.0, 0, 0, true},
                            {"thick, b = 0 (expm1)", 1.0, 50.0, 0.0, 0.0},
                            {"thick, b > 0 (erfcx)", 1.0, 50.0, 0.1, 5.0},
                            {"thick, b < 0 (Dawson)", 1.5, 50.0, -0.9, -0.1}};
  std::mt19937_64 rng(42);
  for (const auto& g : regimes) {
    std::vector<std::pair<double, double>> args(4096);
    std::uniform_real_distribution<double> la(std::log(g.a_lo), std::log(g.a_hi)), ur(g.r_lo, g.r_hi), u01(0, 1);
    for (auto& p : args) {
      if (g.steep) {
        const double m = std::exp(la(rng));
        p.first = 2 * m * u01(rng);
        p.second = 2 * (m - p.first);
      } else {
        p.first = std::exp(la(rng));
        p.second = p.first * ur(rng);
      }
    }
    double worst = 0;
    for (std::size_t i = 0; i < 256; ++i) {
      const auto w = sweep::piece_weights(args[i].first, args[i].second);
      const auto ref = test::reference_weights(args[i].first, args[i].second);
      worst = std::max({worst, static_cast<double>(std::abs(w.front - ref.front) / ref.front),
                        static_cast<double>(std::abs(w.back - ref.back) / ref.back)});
    }
    double sink = 0;
    const int reps = 200;
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < reps; ++r)
      for (const auto& [a, b] : args) {
        const auto w = sweep::piece_weights(a, b);
        sink += w.front + w.back;
      }
    const double ns = seconds_since(t0) * 1e9 / (reps * static_cast<double>(args.size()));
    emit({{"case", "integral"},
          {"regime", g.name},
          {"ns_per_piece", ns},
          {"worst_rel_error", worst},
          {"sink", sink > 0}});
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Kernel benchmarks (one thread, whole image); one JSON line per measurement."};
  std::vector<std::string> scene_args;
  std::vector<int> sizes = {512, 1024};
  int rounds = 3;
  bool reference = false;
  std::string which = "all";
  std::vector<std::string> compare_png;
  bool quantize = false;
  std::string reference_out;
  std::vector<std::string> sets;
  double step = 1.0 / 16;
  app.add_option("--compare", compare_png, "IMAGE REFERENCE: print the error of IMAGE against REFERENCE and exit")
      ->expected(2);
  app.add_flag("--quantize", quantize,
               "with --compare: quantise IMAGE to 8 bits per channel first (as a PNG stores it)");
  app.add_option("--reference-out", reference_out,
                 "write the converged reference of --scene at --sizes as EXR and exit");
  app.add_option("--set", sets, "with --reference-out: override a scene key (key.path=value)");
  app.add_option("--step", step, "with --reference-out: reference sample step in cells (default 1/16)")
      ->check(CLI::Range(1e-4, 1.0));
  app.add_option("--scene", scene_args, "scene files (default: ../shared/scenes/{fuel,lobster,cthead,mri_head}.json)");
  app.add_option("--sizes", sizes, "square image sizes")->check(CLI::Range(1, 16384));
  app.add_option("--rounds", rounds, "timed frames per case (after one warm-up)")->check(CLI::Range(1, 1000));
  std::string view_set = "all";
  app.add_option("--views", view_set, "all (three views) or default (the scene's own)")
      ->check(CLI::IsMember({"all", "default"}));
  app.add_flag("--reference", reference, "also render the converged reference and report the error (slow)");
  app.add_option("--case", which, "frame, integral or all")->check(CLI::IsMember({"frame", "integral", "all"}));
  CLI11_PARSE(app, argc, argv);
  try {
    if (!compare_png.empty()) {
      // colour only: VTK's PNGs carry no alpha, so alpha would count against it unfairly
      sweep::Image a = sweep::read_image(compare_png[0]);
      if (quantize)
        for (float& v : a.rgba) v = static_cast<float>(sweep::quantize8(v)) / 255.0f;
      const auto d = sweep::compare_colour(std::move(a), sweep::read_image(compare_png[1]));
      emit({{"case", "compare"},
            {"image", compare_png[0]},
            {"reference", compare_png[1]},
            {"quantized", quantize},
            {"same_size", d.same_size},
            {"rmse", d.rmse},
            {"max_abs", d.max_abs},
            {"differing_pixels", d.differing_pixels}});
      return 0;
    }
    if (!reference_out.empty()) {
      if (scene_args.size() != 1 || sizes.size() != 1)
        throw std::invalid_argument("--reference-out needs exactly one --scene and one --sizes value");
      write_reference(scene_args[0], sizes[0], sets, step, reference_out);
      return 0;
    }
    std::vector<fs::path> scenes;
    if (scene_args.empty()) {
      const fs::path dir = fs::path(PARZ_DEFAULT_SCENES_DIR);
      for (const char* n : {"fuel.json", "lobster.json", "cthead.json", "mri_head.json"})
        if (fs::exists(dir / n)) scenes.push_back(dir / n);
      if (scenes.empty())
        std::fprintf(stderr, "SKIPPED: no scene files in %s; pass --scene FILE\n", dir.string().c_str());
    } else {
      for (const auto& s : scene_args) scenes.emplace_back(s);
    }
    std::vector<ViewSpec> views = {{"scene", {}},
                                   {"az0-el0", {"camera.azimuth=0", "camera.elevation=0"}},
                                   {"az120-el-35", {"camera.azimuth=120", "camera.elevation=-35"}}};
    if (view_set == "default") views.resize(1);
    if (which == "integral" || which == "all") bench_integral();
    if (which == "frame" || which == "all") bench_frames(scenes, sizes, views, rounds, reference);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_kernel: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
