// parzsweep: the command-line program. Thin by design: it parses arguments, calls the
// libraries, and turns their exceptions into one clear line on stderr and an exit code.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <thread>

#include "parz/analysis/html_report.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/threads.hpp"
#include "parz/base/error.hpp"
#include "parz/sweep/generators.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/memory.hpp"
#include "parz/base/output.hpp"
#include "parz/sweep/volume_io.hpp"
#include "commands.hpp"
#include "render_job.hpp"
#ifdef PARZ_WITH_MPI
#include "mpi_render.hpp"
#endif
#include "parz/distributed/strategy.hpp"

namespace {

namespace fs = std::filesystem;
using namespace parz;
using nlohmann::json;

using app::kExitInput;
using app::kExitInternal;
using app::kExitOutput;
using app::kExitUsage;

const char* kExitCodes =
    "Exit codes: 0 ok, 1 bad input (scene, volume, value), 2 usage (unknown command, option,\n"
    "policy or parameter), 3 output not writable, 4 internal error.";

/// A subcommand's help footer: two or three examples to copy, then the exit codes.
std::string footer(const char* examples, const char* extra = "") {
  return std::string("Examples:\n") + examples + "\n\n" + kExitCodes + extra;
}

void print_summary(const sweep::Volume& v) {
  std::printf("volume    %s\n", v.origin.c_str());
  std::printf("dims      %lld x %lld x %lld (%lld samples)\n", static_cast<long long>(v.nx()),
              static_cast<long long>(v.ny()), static_cast<long long>(v.nz()), static_cast<long long>(v.count()));
  std::printf("type      %s\n", std::string(to_string(v.type)).c_str());
  std::printf("spacing   %g %g %g\n", v.spacing[0], v.spacing[1], v.spacing[2]);
  std::printf("range     [%g, %g]\n", v.value_min, v.value_max);
  std::printf("nan/inf   %llu", static_cast<unsigned long long>(v.non_finite_count));
  if (v.non_finite_count) std::printf(" (first at index %lld)", static_cast<long long>(v.first_non_finite));
  std::printf("\n");
  const int bins = 16;
  const auto h = histogram(v, bins);
  std::uint64_t peak = 1;
  for (auto c : h) peak = std::max(peak, c);
  std::printf("histogram (%d bins over the range)\n", bins);
  const double w = (v.value_max - v.value_min) / bins;
  for (int b = 0; b < bins; ++b) {
    const int bar = static_cast<int>(40.0 * static_cast<double>(h[b]) / static_cast<double>(peak));
    std::printf("  %12g  %10llu  %s\n", v.value_min + b * w, static_cast<unsigned long long>(h[b]),
                std::string(static_cast<std::size_t>(bar), '#').c_str());
  }
}

sched::TileSpec tile_spec(const std::string& tiles, const std::string& tile_size) {
  if (!tile_size.empty()) return sched::TileSpec::parse(tile_size, sched::TileSpec::Kind::size);
  return sched::TileSpec::from_text(tiles.empty() ? app::defaults::kTiles : tiles);
}

// One line for stderr: control bytes (a NUL in a path, a newline in a value) escaped, and a
// message quoting a huge value cut in its middle, so that the file name and the reason at its
// two ends both show.
std::string one_line(std::string_view m) {
  std::string s;
  for (unsigned char c : m) {
    if (c < 0x20 || c == 0x7f) {
      static const char* hex = "0123456789abcdef";
      s += "\\x";
      s += hex[c >> 4];
      s += hex[c & 15];
    } else {
      s += static_cast<char>(c);
    }
  }
  constexpr std::size_t kHead = 1200, kTail = 400;
  if (s.size() > kHead + kTail + 64)
    s = s.substr(0, kHead) + " [... " + std::to_string(s.size() - kHead - kTail) + " bytes cut ...] " +
        s.substr(s.size() - kTail);
  return s;
}

void error_line(const char* kind, std::string_view what) {
  std::fprintf(stderr, "parzsweep: %s: %s\n", kind, one_line(what).c_str());
}

/// The colour error of `image` against a reference image (premultiplied colour, which is
/// colour over black: an EXR of ours, or a PNG or another renderer's image over black).
json reference_error(const sweep::Image& image, sweep::Image ref, const std::string& path) {
  const auto d = sweep::compare_colour(image, std::move(ref));
  return {{"against", path},
          {"channels", "rgb"},
          {"rmse", d.rmse},
          {"max_abs", d.max_abs},
          {"differing_pixels", d.differing_pixels}};
}

int cmd_render(const std::string& scene_path, const std::vector<std::string>& sets, app::RenderOptions opts,
               const std::string& out, const std::string& report, bool png_alpha, const std::string& reference,
               const std::string& cost_image) {
  if (!out.empty()) app::check_output_path(out, {".png", ".exr"});
  if (!report.empty()) app::check_output_path(report, {".json"});
  if (!cost_image.empty()) app::check_output_path(cost_image, {".npy", ".exr"});
  opts.cost_image = !cost_image.empty();
  if (!out.empty() || !reference.empty() || fs::path(cost_image).extension() == ".exr")
    sweep::require_image_io();  // before the frame, not after it
  json j = app::read_scene_or_volume(scene_path);
  if (sweep::is_volume_path(scene_path))  // a bare volume: the scene made for it, shown so that --set can refine it
    std::printf("scene for %s (refine with --set KEY=VALUE; `parzsweep scene %s > scene.json` writes it):\n  %s\n",
                scene_path.c_str(), scene_path.c_str(), j.dump().c_str());
  for (const auto& s : sets) sweep::apply_override(j, s);
  const app::RenderJob job(j, fs::absolute(scene_path).parent_path(), scene_path);
  std::optional<sweep::Image> ref;
  if (!reference.empty()) {  // read and checked before the frame, so that a bad one costs nothing
    ref.emplace(sweep::read_image(reference));
    if (ref->width != job.scene().width || ref->height != job.scene().height)
      throw parz::InputError(reference + ": image is " + std::to_string(ref->width) + "x" +
                             std::to_string(ref->height) + ", the render is " + std::to_string(job.scene().width) +
                             "x" + std::to_string(job.scene().height));
  }
  const auto result = job.run(opts);
  json r = result.report;
  if (ref) r["error_vs_reference"] = reference_error(result.image, std::move(*ref), reference);
  std::printf("%s: %dx%d, policy %s%s%s, %d threads, tiles %s (%zu)\n", scene_path.c_str(), job.scene().width,
              job.scene().height, r["policy"].get<std::string>().c_str(),
              r["params"].get<std::string>().empty() ? "" : ":", r["params"].get<std::string>().c_str(), opts.threads,
              opts.tiles.str().c_str(), r["tile_count"].get<std::size_t>());
  std::printf("frame %.2f ms (prepare %.2f ms), makespan %.2f ms, makespan/LB %.3f, efficiency %.3f, points %llu\n",
              1e3 * r["frame_s"].get<double>(), 1e3 * r["prepare_s"].get<double>(), 1e3 * r["makespan_s"].get<double>(),
              r["makespan_over_lb"].get<double>(), r["efficiency"].get<double>(),
              static_cast<unsigned long long>(r["counters"]["points"].get<std::uint64_t>()));
  if (r.contains("common_bound_s"))
    std::printf(
        "common bound %.2f ms (%s; the tiling's tiles on one thread: %.2f ms of work), makespan/bound %.3f, "
        "redundant work %.2f ms\n",
        1e3 * r["common_bound_s"].get<double>(), r["bound_binds"].get<std::string>().c_str(),
        1e3 * r["tiling_work_s"].get<double>(), r["makespan_over_common_bound"].get<double>(),
        1e3 * r["redundant_work_s"].get<double>());
  if (r.contains("frame_s_min"))
    std::printf("%d frames: min %.2f ms, median %.2f ms\n", opts.repeat, 1e3 * r["frame_s_min"].get<double>(),
                1e3 * r["frame_s_median"].get<double>());
  if (r.contains("error"))
    std::printf("image vs serial render: %s (max abs %.3g, rmse %.3g)\n",
                r["error"]["identical"].get<bool>() ? "bit-identical" : "DIFFERENT",
                r["error"]["max_abs"].get<double>(), r["error"]["rmse"].get<double>());
  if (r.contains("error_vs_reference"))
    std::printf("image vs %s: rmse %.3g, max abs %.3g (colour)\n", reference.c_str(),
                r["error_vs_reference"]["rmse"].get<double>(), r["error_vs_reference"]["max_abs"].get<double>());
  if (opts.cost_image) {
    double total = 0;
    for (double s : result.cost.seconds) total += s;
    r["cost_image"] = {{"path", cost_image},
                       {"total_s", total},
                       {"spread_by", "the kernel's per-pixel work estimate (points projected into each pixel)"}};
  }
  app::write_render_outputs(result.image, job.scene(), out, png_alpha, r, report,
                            opts.cost_image ? &result.cost : nullptr, cost_image);
  if (!out.empty()) std::printf("wrote %s\n", out.c_str());
  if (opts.cost_image)
    std::printf(
        "wrote %s (the last frame's seconds per pixel, %.2f ms in all: parzsweep simulate --cost-image reads it)\n",
        cost_image.c_str(), 1e3 * r["cost_image"]["total_s"].get<double>());
  if (!report.empty()) std::printf("wrote %s\n", report.c_str());
  if (r.contains("error") && !r["error"]["identical"].get<bool>()) {
    std::fprintf(stderr, "parzsweep: internal error: the parallel image differs from the serial one\n");
    return kExitInternal;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  parz::install_cleanup_handlers();
  CLI::App app{"parzsweep: tiled RZSweep volume rendering under pluggable load-balancing policies."};
  app.footer(
      footer("  parzsweep demo                                  # every policy on the built-in scene\n"
             "  parzsweep render ../shared/scenes/fuel.json --threads 2 --out fuel.png\n"
             "  parzsweep simulate ../shared/scenes/lobster.json --threads 1,16,256 --out sim/"));
  app.set_version_flag("--version", std::string("parzsweep ") + PARZ_VERSION);
  app.option_defaults()->always_capture_default();  // every option's default in its --help
  app.require_subcommand(1);

  // render
  auto* render =
      app.add_subcommand("render", "Render a scene file under a policy; report timing, balance and image error");
  std::string scene, out, report, policy, tiles, tile_size;
  std::vector<std::string> sets;
  app::RenderOptions ropts;
  ropts.threads = app::defaults::render_threads();
  bool no_check = false, png_alpha = false;
  std::string reference, render_cost_image;
  render
      ->add_option("SCENE", scene,
                   "scene file (JSON; keys in docs/kernel.md), or a volume file (.nhdr/.nrrd, .mhd/.mha, .vti, "
                   ".nii/.nii.gz, .raw): rendered with the scene `parzsweep scene VOLUME` prints")
      ->required();
  render->add_option(
      "--policy", policy,
      "NAME[:key=value,...] (see `parzsweep policies`; default " + policies::builtin_registry().default_policy + ")");
  render
      ->add_option("--threads", ropts.threads,
                   "worker threads (may exceed the cores; default " + std::to_string(ropts.threads) + ", the cores)")
      ->check(CLI::Range(1, 1024));
  auto* tiles_opt = render->add_option(
      "--tiles", tiles,
      std::string("tile grid by count, CxR, or by pixel size, WxHpx (default ") + app::defaults::kTiles + ")");
  render->add_option("--tile-size", tile_size, "tile grid by pixel size, WxH (ragged last row/column)")
      ->excludes(tiles_opt);
  render->add_option("--set", sets, "override a scene key, e.g. --set camera.azimuth=37 (value read as JSON)");
  render->add_option("--out", out,
                     "write the image (.png 8-bit RGB over image.background, .exr premultiplied float RGBA)");
  render->add_flag("--png-alpha", png_alpha,
                   "write the PNG as straight-alpha RGBA instead of RGB over image.background");
  render->add_option("--report", report, "write run.json (timing, per-worker balance, tasks, counters, image error)");
  render->add_option("--repeat", ropts.repeat, "render K frames; report each, min and median")
      ->check(CLI::Range(1, 100000));
  render->add_flag("--no-check", no_check, "skip the serial render used for the image-error check");
  render->add_option("--reference", reference,
                     "also report the colour error (rmse, max abs) against this image, e.g. a converged reference "
                     "(bench_kernel --reference-out) or another renderer's output over black");
  render->add_option(
      "--cost-image", render_cost_image,
      "write the last frame's cost per pixel in seconds (.npy float64, or .exr float32 in R, G and B): each "
      "task's measured time spread over its pixels by the kernel's work estimate. `simulate --cost-image` "
      "reads it (give --task-cost-us 0 there: the task times already hold the framework's share). Use --repeat 3 or "
      "more: a process's first frame is slower");
  std::string distribute;
  int fail_rank = -1;
  render->add_option("--distribute", distribute,
                     "under mpirun: render one frame on the job's ranks, tiles to ranks by this strategy "
                     "(static, dynamic[:batch=K], cost-lpt[:reserve=F]; `parzsweep strategies`), each rank's tiles "
                     "over --threads by --policy; rank 0 writes the image and run.json (docs/distributed.md)");
  render
      ->add_option("--fail-rank", fail_rank,
                   "with --distribute, for testing the failure path: this rank throws after its first tiles")
      ->check(CLI::Range(0, 1 << 20));
  bool measure_broadcast = false;
  render->add_flag(
      "--measure-broadcast", measure_broadcast,
      "with --distribute: also time a broadcast of the volume's samples from rank 0 (per_rank broadcast_s), "
      "against every rank reading it (load_s)");
  render->footer(
      footer("  parzsweep render ../shared/scenes/fuel.json --threads 2 --policy fifo --tiles 4x4 --out fuel.png\n"
             "  parzsweep render scene.json --policy timestamp-resplit:quantum_ms=5 --report run.json\n"
             "  parzsweep render scene.json --set camera.azimuth=60 --set image.width=1024 --out big.exr"));

  auto* pol =
      app.add_subcommand("policies", "List every scheduling policy with its description, parameters and defaults");
  bool policies_markdown = false;
  pol->add_flag("--markdown", policies_markdown,
                "print the table of docs/policies.md instead: traits (bands, splits, deterministic, keeps state, "
                "spawns), granularity, parameters, locking, origin");
  pol->footer(
      footer("  parzsweep policies\n  parzsweep policies --markdown\n"
             "  parzsweep render scene.json --policy job-sharing:band_rows=2,min_rows=2"));
  auto* strat =
      app.add_subcommand("strategies", "List every rank-level strategy (render --distribute) with its parameters");
  strat->footer(footer(
      "  parzsweep strategies\n  mpirun -np 4 parzsweep render scene.json --distribute dynamic:batch=2 --threads 2"));

  std::string info_path, non_finite = "reject";
  auto* info =
      app.add_subcommand("info", "Print a volume's dims, type, spacing, value range, histogram and NaN/Inf count");
  info->footer(footer("  parzsweep info ../shared/data/fuel_64x64x64_uint8.nhdr\n  parzsweep info head.nii.gz"));
  info->add_option("VOLUME", info_path, "a .nhdr/.nrrd, .mhd/.mha, .vti, .nii/.nii.gz or name_XxYxZ_type.raw file")
      ->required();
  info->add_option("--non-finite", non_finite, "NaN/Inf samples: reject (error) or transparent (count and continue)")
      ->check(CLI::IsMember({"reject", "transparent"}));

  std::string scene_volume, scene_out;
  auto* scn =
      app.add_subcommand("scene", "Print the scene `render VOLUME` uses for a volume (to edit, or to --set from)");
  scn->add_option("VOLUME", scene_volume, "a .nhdr/.nrrd, .mhd/.mha, .vti, .nii/.nii.gz or name_XxYxZ_type.raw file")
      ->required();
  scn->add_option("--out", scene_out, "write it to this .json file instead of printing it");
  scn->footer(
      footer("  parzsweep scene ../shared/data/fuel_64x64x64_uint8.nhdr > fuel.json\n"
             "  parzsweep render fuel.json --set transfer_function.threshold=60 --out fuel.png",
             "\n\nThe scene: the volume by absolute path; a threshold transfer function at Otsu's threshold of the "
             "volume's histogram (max opacity 0.5); an orthographic camera at azimuth 30, elevation 20 (the "
             "shared scenes'); 512x512; early termination 1e-4 and empty-space skipping."));

  std::string convert_in, convert_out, convert_non_finite = "reject";
  auto* conv = app.add_subcommand(
      "convert", "Read a volume in any supported format and write it as NRRD (.nhdr + .raw, or .nrrd)");
  conv->add_option("IN", convert_in, "a .nhdr/.nrrd, .mhd/.mha, .vti, .nii/.nii.gz or name_XxYxZ_type.raw file")
      ->required();
  conv->add_option("OUT", convert_out, "OUT.nhdr (with OUT.raw beside it) or OUT.nrrd")->required();
  conv->add_option("--non-finite", convert_non_finite, "NaN/Inf samples: reject (error) or transparent (keep them)")
      ->check(CLI::IsMember({"reject", "transparent"}));
  conv->footer(
      footer("  parzsweep convert head.nii.gz head.nhdr\n"
             "  parzsweep convert volume.vti volume.nrrd"));

  std::string demo_dir = "demo-out";
  std::vector<std::string> demo_sets;
  auto* demo =
      app.add_subcommand("demo", "The main job on the built-in scene: every policy at 1 and 2 threads, two tilings");
  demo->footer(
      footer("  parzsweep demo\n  parzsweep demo --out demo-out --set image.width=256 --set image.height=256"));
  demo->add_option("--out", demo_dir, "directory for the images (created if missing)");
  demo->add_option("--set", demo_sets, "override a key of the built-in scene (e.g. image.width=128)");

  app::ProfileArgs pa;
  auto* prof =
      app.add_subcommand("profile", "Measure what any rect of a scene's frame costs on one thread; fit the cost model");
  prof->add_option("SCENE", pa.scene, "scene file (JSON)")->required();
  prof->add_option("--set", pa.sets, "override a scene key (value read as JSON)");
  prof->add_option("--out", pa.out, "write PROFILE.json (measurements, model, fit error)");
  prof->add_option("--sizes", pa.sizes, "calibration tile sides in pixels, increasing (default 8 24 56)")
      ->check(CLI::Range(1, 65536));
  prof->add_option("--repeat", pa.repeat, "passes over each calibration grid; each rect keeps its fastest (default 2)")
      ->check(CLI::Range(1, 100));
  prof->add_flag("--validate", pa.validate,
                 "also time the tasks of 4x4..32x32 tiles, 64x64-px tiles and 1/4/16-row bands and compare");
  prof->footer(
      footer("  parzsweep profile ../shared/scenes/lobster.json --out lobster.prof.json --validate\n"
             "  parzsweep profile scene.json --sizes 8 24 56 --repeat 3 --out p.json"));

  app::SimulateArgs sa;
  std::string sim_tiles, sim_tile_size, sim_sync = "machine";
  auto* sim = app.add_subcommand(
      "simulate", "Run the policies at many worker counts in virtual time on a cost profile (or emulate them)");
  sim->add_option("SCENE", sa.scene, "scene file (profiled first on one thread); or give --profile or --cost-image");
  sim->add_option("--cost-image", sa.cost_image,
                  "a per-pixel cost image instead of a scene, seconds per pixel: .npy (float64 or float32, shape "
                  "(height, width), numpy.save's) or EXR or any image OpenImageIO reads (its first channel): any "
                  "renderer's timing image, priced additively (docs/simulator.md); `render --cost-image` writes one");
  sim->add_option("--task-cost-us", sa.task_cost_us,
                  "with --cost-image: microseconds each task costs besides its pixels (default: the framework's "
                  "measured per-task overhead)")
      ->check(CLI::Range(0.0, 1e6));
  sim->add_option("--profile", sa.profiles,
                  "a PROFILE.json from `parzsweep profile`; repeat it for a sequence of frames (a camera orbit), "
                  "simulated in order on one policy object per case, each frame summarised in OUT/frames.jsonl");
  sim->add_option("--set", sa.sets, "override a scene key (with SCENE)");
  sim->add_option("--policies", sa.policies, "all, or NAME[:k=v,...],NAME,... (default all)");
  sim->add_option("--threads", sa.threads,
                  std::string("worker counts, e.g. 1,2,4,...,1024 (default ") + app::defaults::kSimulateThreads + ")");
  auto* sim_tiles_opt = sim->add_option(
      "--tiles", sim_tiles,
      std::string("tile grid by count, CxR, or by pixel size, WxHpx (default ") + app::defaults::kTiles + ")");
  sim->add_option("--tile-size", sim_tile_size, "tile grid by pixel size, WxH")->excludes(sim_tiles_opt);
  sim->add_option("--out", sa.out, "directory for one run.json per case (created if missing)")->required();
  sim->add_flag("--emulate", sa.emulate,
                "real executor and threads (P <= 256), a renderer sleeping for the modelled costs");
  sim->add_option("--scale", sa.scale, "emulation: sleep this many times the modelled cost (default 20)")
      ->check(CLI::Range(1.0, 1e6));
  sim->add_option("--seed", sa.seed, "seed of the stealing model's victim choice and of --jitter (default 1)");
  sim->add_option("--jitter", sa.jitter,
                  "simulated: each band's price times 1 + J*u, u uniform in [-1, 1) (default 0: the profile's prices); "
                  "with --runs, shows how far a timing-dependent policy's schedule moves with noise")
      ->check(CLI::Range(0.0, 0.5));
  sim->add_option("--runs", sa.runs,
                  "run each case N times (seeds SEED..SEED+N-1, or N emulations) and record the median run, every "
                  "run's makespan in run.json's runs_makespan_s (default 1)")
      ->check(CLI::Range(1, 1000));
  sim->add_option("--ranks", sa.ranks,
                  "rank level: simulate R ranks x --threads each, e.g. 1,2,4,...,64 (render --distribute's engine; "
                  "docs/distributed.md)");
  sim->add_option("--distribute", sa.distribute, "with --ranks: a rank strategy, repeatable (default: every one)");
  sim->add_option("--latency-us", sa.latency_us, "with --ranks: microseconds per message (default 20)")
      ->check(CLI::Range(0.0, 1e6));
  sim->add_option("--gbytes-per-s", sa.gbytes_per_s, "with --ranks: bandwidth of a message's bytes (default 1)")
      ->check(CLI::Range(1e-6, 1e6));
  sim->add_option("--frames", sa.frames,
                  "times the frame (or the --profile sequence) is played per case on one policy object, the last "
                  "frame recorded (previous-frame learns from the one before)")
      ->check(CLI::Range(1, 1000));
  sim->add_option(
         "--synchronisation", sim_sync,
         "machine: the executor's start and wake-up costs as measured at min(P, the profiling machine's cores), "
         "for a machine with a core per worker; oversubscribed: as measured at P, for P threads on that "
         "machine's cores (as real runs of a sleeping renderer and --emulate are); off (default machine; "
         "docs/simulator.md \"Synchronisation priced\")")
      ->check(CLI::IsMember({"machine", "oversubscribed", "off"}));
  sim->add_flag("--accept-model-error", sa.accept_model_error,
                "simulate even when the profile's model misses its held-out goal (median <= 10%, p90 <= 25% on its "
                "probes and on profile --validate's tilings); the results then carry that error (also: "
                "PARZSWEEP_ACCEPT_MODEL_ERROR=1)");
  sim->footer(footer(
      "  parzsweep simulate --profile lobster.prof.json --policies all --threads 1,4,16,64,256 --out sim/\n"
      "  parzsweep simulate --cost-image pixel-seconds.exr --task-cost-us 20 --threads 4,64 --out sim/\n"
      "  parzsweep simulate scene.json --policies fifo,job-sharing --threads 64 --jitter 0.02 --runs 9 --out sim/\n"
      "  parzsweep simulate --profile p.json --threads 4,16 --emulate --out emu/"));

  app::ReportArgs ra;
  auto* rep = app.add_subcommand("report", "Turn run.json files into one HTML report (table, Gantt, heat map, curves)");
  rep->add_option("RUN_OR_DIR", ra.inputs, "run.json files, or directories of them (render --report, simulate --out)")
      ->required();
  rep->add_option("--out", ra.out, "write the self-contained report.html");
  rep->add_option("--trace", ra.trace, "write the first run's Chrome trace-event JSON (Perfetto, chrome://tracing)");
  rep->add_option("--image", ra.image, "a PNG of the frame, drawn under the tile-cost heat map");
  rep->add_option("--title", ra.title, "the report's title");
  rep->add_option(
      "--gantt", ra.gantt,
      "draw the runs matching key=value pairs, e.g. 'policy=job-sharing,P=64' (keys: policy, P, mode, scene, "
      "tiles); repeatable, a run matching any is drawn; --trace exports the first match");
  rep->add_option("--max-gantt", ra.max_gantt, "draw at most this many Gantt charts")->check(CLI::Range(0, 100000));
  rep->footer(
      footer("  parzsweep report sim/ --out report.html --trace trace.json\n"
             "  parzsweep report sweep-out/ --out report.html\n"
             "  parzsweep report run.json --image frame.png --out report.html"));

  app::SweepArgs swa;
  auto* swp =
      app.add_subcommand("sweep", "Run a sweep spec (scenes x policies x threads x tilings x repeats); resumable");
  swp->add_option("SPEC", swa.spec, "sweep spec (JSON; keys in docs/sweeps.md)")->required();
  swp->add_option("--out", swa.out, "directory for results.jsonl, results.csv, runs/, report.html");
  swp->add_flag("--resume", swa.resume, "skip the runs already recorded in DIR/results.jsonl");
  swp->add_flag("--dry-run", swa.dry_run, "print the run count and an estimated time; run nothing");
  swp->footer(
      footer("  parzsweep sweep spec.json --dry-run\n"
             "  parzsweep sweep spec.json --out sweep-out\n"
             "  parzsweep sweep spec.json --out sweep-out --resume",
             "\nAn interrupted sweep (SIGINT, SIGTERM) exits 130 after the current run."));

  const std::vector<std::string> commands = {"render",  "policies", "strategies", "info",  "convert", "demo",
                                             "profile", "simulate", "report",     "sweep", "scene"};
  if (argc > 1 && argv[1][0] != '-') {
    const std::string cmd = argv[1];
    if (std::find(commands.begin(), commands.end(), cmd) == commands.end()) {
      std::string list;
      for (const auto& c : commands) list += (list.empty() ? "" : ", ") + c;
      std::fprintf(stderr, "parzsweep: error: unknown command '%s' (valid: %s; see --help)\n", cmd.c_str(),
                   list.c_str());
      return kExitUsage;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    std::printf("%s\n", e.what());
    return 0;
  } catch (const CLI::ParseError& e) {
    error_line("error", e.what());
    return kExitUsage;
  }

  try {
    if (*render) {
      ropts.policy = policy;
      ropts.check = !no_check;
      ropts.tiles = tile_spec(tiles, tile_size);  // a bad tiling or policy is a UsageError (exit 2)
      policies::builtin_registry().create(policy.empty() ? policies::builtin_registry().default_policy : policy);
      if (!distribute.empty()) {
        dist::builtin_strategies().resolve(distribute);
        if (ropts.repeat != 1) throw UsageError("render --distribute renders one frame (no --repeat)");
        if (!reference.empty()) throw UsageError("render --distribute: --reference is not supported yet");
        if (!render_cost_image.empty()) throw UsageError("render --distribute: --cost-image is not supported yet");
#ifdef PARZ_WITH_MPI
        return app::cmd_render_mpi(
            {scene, sets, ropts, distribute, out, report, png_alpha, fail_rank, measure_broadcast}, argc, argv);
#else
        error_line("error",
                   "render --distribute: this parzsweep was built without MPI (install libopenmpi-dev, "
                   "scripts/bootstrap does, and rebuild)");
        return kExitUsage;
#endif
      }
      if (fail_rank >= 0) {
        error_line("error", "render --fail-rank needs --distribute");
        return kExitUsage;
      }
      return cmd_render(scene, sets, ropts, out, report, png_alpha, reference, render_cost_image);
    }
    if (*strat) {
      std::printf("%s", dist::builtin_strategies().help().c_str());
      return 0;
    }
    if (*pol) {
      const auto& reg = policies::builtin_registry();
      std::printf("%s", (policies_markdown ? reg.markdown() : reg.help()).c_str());
      return 0;
    }
    if (*info) {
      sweep::LoadOptions opts;
      opts.non_finite =
          non_finite == "transparent" ? sweep::NonFinitePolicy::transparent : sweep::NonFinitePolicy::reject;
      print_summary(sweep::read_volume(info_path, opts));
      return 0;
    }
    if (*scn) {
      if (!sweep::is_volume_path(scene_volume))
        throw UsageError("scene: '" + parz::short_text(scene_volume) +
                         "' is not a volume file (.nhdr/.nrrd, .mhd/.mha, .vti, .nii/.nii.gz, .hdr or .raw)");
      const json j = sweep::scene_for_volume(scene_volume);
      if (scene_out.empty()) {
        std::printf("%s\n", parz::dump_for_file(j).c_str());
      } else {
        app::check_output_path(scene_out, {".json"});
        app::write_json_file(j, scene_out);
        std::printf("wrote %s\n", scene_out.c_str());
      }
      return 0;
    }
    if (*conv) {
      sweep::LoadOptions opts;
      opts.non_finite =
          convert_non_finite == "transparent" ? sweep::NonFinitePolicy::transparent : sweep::NonFinitePolicy::reject;
      const auto v = sweep::read_volume(convert_in, opts);
      sweep::write_nrrd(v, convert_out);
      std::printf("wrote %s (%lld x %lld x %lld %s, spacing %g %g %g)\n", convert_out.c_str(),
                  static_cast<long long>(v.nx()), static_cast<long long>(v.ny()), static_cast<long long>(v.nz()),
                  std::string(to_string(v.type)).c_str(), v.spacing[0], v.spacing[1], v.spacing[2]);
      return 0;
    }
    if (*demo) return app::cmd_demo(demo_dir, demo_sets);
    if (*prof) return app::cmd_profile(pa);
    if (*swp) {
      if (!swa.dry_run && swa.out.empty()) {
        std::fprintf(stderr, "parzsweep: error: sweep: give --out DIR (or --dry-run)\n");
        return kExitUsage;
      }
      return app::cmd_sweep(swa);
    }
    if (*rep) {
      if (ra.out.empty() && ra.trace.empty()) {
        std::fprintf(stderr, "parzsweep: error: report: give --out report.html and/or --trace trace.json\n");
        return kExitUsage;
      }
      try {
        for (const auto& g : ra.gantt) analysis::parse_run_selector(g);
      } catch (const UsageError& e) {
        throw UsageError(std::string("--gantt: ") + e.what());
      }
      return app::cmd_report(ra);
    }
    if (*sim) {  // every refusal here is a UsageError (exit 2)
      if (int(!sa.scene.empty()) + int(!sa.profiles.empty()) + int(!sa.cost_image.empty()) != 1)
        throw UsageError("simulate: give one of SCENE, --profile PROFILE.json or --cost-image IMAGE");
      if (sa.task_cost_us >= 0 && sa.cost_image.empty())
        throw UsageError("simulate --task-cost-us goes with --cost-image");
      sa.tiles = tile_spec(sim_tiles, sim_tile_size);
      app::parse_policy_list(sa.policies);
      app::parse_thread_list(sa.threads);
      if (!sa.ranks.empty()) {
        app::parse_thread_list(sa.ranks, "--ranks");
        for (const auto& d : sa.distribute) dist::builtin_strategies().resolve(d);
        if (sa.emulate || sa.profiles.size() > 1 || sa.runs > 1)
          throw UsageError("simulate --ranks: one frame in virtual time (no --emulate, one --profile, one run)");
      } else if (!sa.distribute.empty()) {
        throw UsageError("simulate --distribute needs --ranks");
      }
      if (!(sa.jitter >= 0 && sa.jitter <= 0.5))  // CLI::Range lets NaN through
        throw UsageError("--jitter: Value " + std::to_string(sa.jitter) + " not in range 0 to 0.5");
      if (sa.emulate && sa.jitter != 0)
        throw UsageError("simulate --jitter is the simulator's noise; --emulate has the host's own");
      if (sa.runs > 1 && sa.profiles.size() > 1)
        throw UsageError("simulate --runs takes one frame, not a --profile sequence");
      sa.synchronisation = analysis::parse_sync_charge(sim_sync);
      return app::cmd_simulate(sa);
    }
  } catch (const std::bad_alloc&) {
    const char* what = parz::current_allocation();
    error_line("error", std::string("out of memory") + (what ? std::string(" while ") + what : std::string()) +
                            " (the estimate before it passed: the system is short of memory, or ulimit -v is tight)");
    return kExitInput;
  } catch (const std::exception& e) {  // the one mapping of errors to exit codes: parz::classify_error
    const ErrorClass c = classify_error(e);
    error_line(c.label, e.what());
    return c.exit_code();
  }
  return 0;
}
