#include "render_job.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <fstream>
#include <optional>

#include "parz/adapter/kernel_tile_renderer.hpp"
#include "parz/analysis/common_bound.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/report.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/memory.hpp"
#include "parz/base/output.hpp"

namespace parz::app {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
}  // namespace

RenderJob::RenderJob(const json& scene, const fs::path& base_dir, const std::string& source) {
  scene_ = sweep::parse_scene(scene, base_dir, source);
  // Errors below come from the volume reader, the transfer function, the camera and the
  // kernel, which do not know the scene: name it in front of theirs.
  try {
    const std::uint64_t pixels = static_cast<std::uint64_t>(scene_.width) * static_cast<std::uint64_t>(scene_.height);
    if (!scene_.volume.generator.empty()) {
      const auto& sz = scene_.volume.size;
      parz::require_memory(
          static_cast<std::uint64_t>(sz[0] * sz[1] * sz[2]) * sizeof(float),
          "volume.size " + std::to_string(sz[0]) + "x" + std::to_string(sz[1]) + "x" + std::to_string(sz[2]),
          "the generated samples");
    }
    parz::require_memory(
        pixels * 4 * sizeof(float),
        "image.width x image.height = " + std::to_string(scene_.width) + "x" + std::to_string(scene_.height),
        "one frame (4 floats per pixel)");
    const auto t0 = std::chrono::steady_clock::now();
    {
      const parz::AllocationScope scope("loading the volume");
      volume_ = sweep::load_volume(scene_);
    }
    load_s_ = since(t0);
    for (int a = 0; a < 3; ++a)
      if (volume_.dims[a] > sweep::Frame::kMaxAxisSamples)
        throw parz::InputError(volume_.origin + ": " + std::to_string(volume_.dims[a]) + " samples along axis " +
                               std::to_string(a) + "; the kernel handles at most " +
                               std::to_string(sweep::Frame::kMaxAxisSamples) + " per axis");
    tf_ = std::make_unique<sweep::TransferFunction>(sweep::make_transfer_function(scene_, volume_));
    const auto t1 = std::chrono::steady_clock::now();
    {
      const parz::AllocationScope scope("classifying the volume's cells");
      cls_ = std::make_unique<sweep::Classification>(volume_, *tf_);
    }
    classify_s_ = since(t1);
    const auto b = sweep::bounds(volume_);
    camera_ = std::make_unique<sweep::Camera>(scene_.camera, b[0], b[1], scene_.width, scene_.height);
  } catch (const parz::InputError& e) {
    throw parz::InputError(source + ": " + e.what());
  }
}

void RenderJob::require_images(int count, bool exact_serial) const {
  const std::uint64_t pixels = static_cast<std::uint64_t>(scene_.width) * static_cast<std::uint64_t>(scene_.height);
  const int buffers = count + (exact_serial && !serial_ ? 1 : 0);
  parz::require_memory(
      pixels * 4 * sizeof(float) * static_cast<std::uint64_t>(buffers),
      scene_.source + ": image.width x image.height = " + std::to_string(scene_.width) + "x" +
          std::to_string(scene_.height),
      std::to_string(buffers) + " frame buffers (4 floats per pixel; --no-check saves the serial one)");
}

const sweep::Image& RenderJob::serial() const {
  if (!serial_) {
    const parz::AllocationScope scope("the serial image of the error check");
    serial_ = std::make_unique<sweep::Image>(scene_.width, scene_.height);
    sweep::Frame frame(*cls_, *camera_, scene_.render);
    frame.render({0, 0, scene_.width, scene_.height}, *serial_);
  }
  return *serial_;
}

const RenderJob::TilingReference& RenderJob::tiling_reference(const std::vector<sched::Rect>& tiles,
                                                              const std::string& key) const {
  const auto found = references_.find(key);
  if (found != references_.end()) return found->second;
  const parz::AllocationScope scope("the reference frame of the common bound");
  sweep::Image image(scene_.width, scene_.height);
  sweep::Frame frame(*cls_, *camera_, scene_.render);
  adapter::KernelTileRenderer renderer(frame, image);
  sched::Executor one(1);
  auto fifo = policies::builtin_registry().create("fifo");
  // two passes, each tile's faster kept (as the profile keeps each rect's fastest): a first
  // pass alone read up to 20% slow (cold caches and pages), and the bound a real run was
  // held to came out below its makespan at 2 threads
  std::map<std::array<int, 4>, std::pair<double, int>> fastest;  // rect -> seconds, rows
  for (int pass = 0; pass < 2; ++pass)
    for (const auto& t : one.run(*fifo, renderer, tiles).tasks) {
      const double d = t.end_s - t.start_s;
      const auto [it, fresh] = fastest.try_emplace({t.rect.x0, t.rect.y0, t.rect.x1, t.rect.y1}, d, t.rect.height());
      if (!fresh) it->second.first = std::min(it->second.first, d);
    }
  TilingReference ref;
  for (const auto& [rect, v] : fastest) {
    ref.work_s += v.first;
    if (v.second > 0) ref.unit_s = std::max(ref.unit_s, v.first / v.second);
  }
  return references_.emplace(key, ref).first->second;
}

analysis::Profile RenderJob::profile(analysis::ProfileOptions options, sweep::Image* image) const {
  sweep::Image local(scene_.width, scene_.height);
  sweep::Image& img = image ? *image : local;
  img = sweep::Image(scene_.width, scene_.height);
  sweep::Frame frame(*cls_, *camera_, scene_.render);
  adapter::KernelTileRenderer renderer(frame, img);
  options.block = sweep::Frame::kBlockPixels;
  analysis::Profile p = analysis::measure_profile(renderer, scene_.width, scene_.height, options);
  p.source = scene_.source;
  p.task_overhead_s = analysis::measure_task_overhead();
  p.sync = analysis::machine_sync();
  return p;
}

std::vector<analysis::ValidationResult> RenderJob::validate(const analysis::Profile& profile, int repeat) const {
  sweep::Image img(scene_.width, scene_.height);
  sweep::Frame frame(*cls_, *camera_, scene_.render);
  adapter::KernelTileRenderer renderer(frame, img);
  return analysis::validate_profile(profile, renderer, analysis::validation_cases(scene_.width, scene_.height), repeat);
}

RenderResult RenderJob::run(const RenderOptions& o) const {
  const auto& reg = policies::builtin_registry();
  auto policy = reg.create(o.policy.empty() ? reg.default_policy : o.policy);
  const auto tiles = sched::make_fitting_tiles(scene_.width, scene_.height, o.tiles);
  require_images(2, o.check);  // the frame, the previous frame's until it is moved, the serial one
  const parz::AllocationScope scope("rendering the frame");
  sched::Executor executor(o.threads);
  RenderResult result;
  json frames = json::array();
  std::vector<double> frame_times;
  for (int f = 0; f < std::max(o.repeat, 1); ++f) {
    sweep::Image image(scene_.width, scene_.height);
    const auto t0 = std::chrono::steady_clock::now();
    sweep::Frame frame(*cls_, *camera_, scene_.render);  // per-frame set-up: bricks, screen bins
    const double setup_s = since(t0);
    adapter::KernelTileRenderer renderer(frame, image);
    const sched::Trace trace = executor.run(*policy, renderer, tiles);
    json fj = analysis::run_record(
        trace, *policy, {"real", scene_.source, scene_.width, scene_.height, o.tiles, tiles.size()}, setup_s);
    frames.push_back({{"frame_s", fj["frame_s"]}, {"makespan_s", fj["makespan_s"]}});
    frame_times.push_back(fj["frame_s"].get<double>());
    result.report = std::move(fj);  // the last frame's full record
    if (o.cost_image && f == std::max(o.repeat, 1) - 1) {
      std::vector<sched::Rect> pixels;  // the kernel's work estimate per pixel: the points projected into it
      pixels.reserve(static_cast<std::size_t>(scene_.width) * static_cast<std::size_t>(scene_.height));
      for (int y = 0; y < scene_.height; ++y)
        for (int x = 0; x < scene_.width; ++x) pixels.push_back({x, y, x + 1, y + 1});
      const std::vector<double> weights = renderer.estimate_costs(pixels);
      result.cost = {scene_.width, scene_.height,
                     analysis::cost_image_from_trace(trace, scene_.width, scene_.height, weights)};
    }
    result.image = std::move(image);
  }
  json& r = result.report;  // run_record's keys, the kernel's own beside them
  r["load_s"] = load_s_;
  r["classify_s"] = classify_s_;
  r["active_cells"] = cls_->active_cells();
  if (o.repeat > 1) {
    r["frames"] = frames;
    std::vector<double> sorted = frame_times;
    std::sort(sorted.begin(), sorted.end());
    r["frame_s_min"] = sorted.front();
    r["frame_s_median"] = sorted.size() % 2 ? sorted[sorted.size() / 2]
                                            : 0.5 * (sorted[sorted.size() / 2 - 1] + sorted[sorted.size() / 2]);
  }
  if (o.check) {
    r["error"] = serial_error_json(result.image, serial());
    // the tiling's common bound, measured once per tiling beside the check (one more frame):
    // real runs rank against it as simulated ones do; noise can put a run a little below it
    const auto& ref = tiling_reference(tiles, o.tiles.str());
    analysis::add_common_bound(r, {ref.work_s, ref.unit_s, o.threads}, "measured");
  }
  return result;
}

json read_scene_or_volume(const fs::path& path) {
  return sweep::is_volume_path(path) ? sweep::scene_for_volume(path) : sweep::read_scene_json(path);
}

json serial_error_json(const sweep::Image& image, const sweep::Image& serial) {
  const auto d = sweep::compare(image, serial);
  return {{"against", "serial single-tile render"},
          {"identical", d.bitwise_equal},
          {"differing_pixels", d.differing_pixels},
          {"max_abs", d.max_abs},
          {"rmse", d.rmse},
          {"psnr", finite_or_null(d.psnr)}};
}

void write_render_outputs(const sweep::Image& image, const sweep::Scene& scene, const std::string& out, bool png_alpha,
                          const json& report, const std::string& report_path, const CostImage* cost,
                          const std::string& cost_path) {
  std::optional<parz::StagedFile> image_file, report_file, cost_file;
  if (cost && !cost_path.empty()) cost_file.emplace(stage_cost_image(*cost, cost_path));
  if (!out.empty()) {
    sweep::ImageWriteOptions wo;
    wo.background = scene.background;
    wo.straight_alpha = png_alpha;
    image_file.emplace(sweep::stage_image(image, out, wo));
  }
  if (!report_path.empty()) {
    report_file.emplace(fs::path(report_path));
    report_file->write(parz::dump_for_file(report) + "\n");
  }
  parz::commit_all(
      {image_file ? &*image_file : nullptr, report_file ? &*report_file : nullptr, cost_file ? &*cost_file : nullptr});
}

void check_output_path(const fs::path& path, const std::vector<std::string>& extensions) {
  const std::string ext = path.extension().string();
  if (std::find(extensions.begin(), extensions.end(), ext) == extensions.end()) {
    std::string list;
    for (const auto& e : extensions) list += (list.empty() ? "" : ", ") + e;
    throw parz::OutputError(path.string() + ": unsupported extension '" + ext + "' (valid: " + list + ")");
  }
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw parz::OutputError(path.string() + ": directory '" + dir.string() + "' does not exist");
  if (::access(dir.c_str(), W_OK) != 0)
    throw parz::OutputError(path.string() + ": directory '" + dir.string() + "' is not writable");
  if (fs::is_directory(path, ec)) throw parz::OutputError(path.string() + ": is a directory");
}

void write_json_file(const json& j, const fs::path& path) {
  parz::write_file_atomically(path, parz::dump_for_file(j) + "\n");
}

}  // namespace parz::app
