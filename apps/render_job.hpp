// A render job: one scene loaded once (volume, transfer function, classification), rendered
// frame after frame under a policy on N threads, with a run report (run.json). Used by the
// `render` and `demo` commands; later commands (sweeps, simulation) build on it.
#pragma once
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cost_image.hpp"
#include "defaults.hpp"
#include "parz/analysis/profile.hpp"
#include "parz/scheduling/rect.hpp"
#include "parz/sweep/image.hpp"
#include "parz/sweep/kernel.hpp"
#include "parz/sweep/scene.hpp"

namespace parz::app {

struct RenderOptions {
  std::string policy;  ///< NAME[:k=v,...]; empty: the registry's default
  int threads = 1;
  sched::TileSpec tiles = sched::TileSpec::from_text(defaults::kTiles);
  int repeat = 1;
  bool check = true;  ///< compare with the serial single-tile render (image error)
  /// Also make the last frame's per-pixel cost image (RenderResult::cost): each task's time
  /// spread by the kernel's per-pixel work estimate (analysis::cost_image_from_trace).
  bool cost_image = false;
};

struct RenderResult {
  sweep::Image image;
  nlohmann::json report;
  CostImage cost;  ///< with RenderOptions::cost_image
};

class RenderJob {
 public:
  /// Parses and loads; throws parz::InputError for a bad scene or volume.
  RenderJob(const nlohmann::json& scene, const std::filesystem::path& base_dir, const std::string& source);
  RenderResult run(const RenderOptions& options) const;
  const sweep::Scene& scene() const { return scene_; }
  const sweep::Classification& classification() const { return *cls_; }
  const sweep::Volume& volume() const { return volume_; }
  const sweep::Camera& camera() const { return *camera_; }
  double load_s() const { return load_s_; }
  double classify_s() const { return classify_s_; }
  /// The single-tile serial render (computed once, on first use).
  const sweep::Image& serial() const;
  /// A tiling's measured reference for the common bound (analysis/common_bound.hpp): its whole
  /// tiles rendered on one thread under fifo, twice, each tile's faster pass kept (computed
  /// once per tiling, on first use):
  /// the tasks' summed time, and the costliest tile's time over its rows (a lower estimate of
  /// its costliest row as a task of its own).
  struct TilingReference {
    double work_s = 0, unit_s = 0;
  };
  const TilingReference& tiling_reference(const std::vector<sched::Rect>& tiles, const std::string& key) const;
  /// The frame's cost profile, measured on the calling thread (analysis::measure_profile with
  /// the kernel's block size); `image`, when given, receives the rendered frame.
  analysis::Profile profile(analysis::ProfileOptions options, sweep::Image* image = nullptr) const;
  /// The profile's predictions against single-thread task times of the validation tilings.
  std::vector<analysis::ValidationResult> validate(const analysis::Profile& profile, int repeat = 2) const;

 private:
  /// InputError naming image.width/height when `count` frame buffers (and the serial image
  /// when `exact_serial` and not yet made) do not fit the memory this process can allocate.
  void require_images(int count, bool exact_serial) const;

  sweep::Scene scene_;
  sweep::Volume volume_;
  std::unique_ptr<sweep::TransferFunction> tf_;
  std::unique_ptr<sweep::Classification> cls_;
  std::unique_ptr<sweep::Camera> camera_;
  double load_s_ = 0, classify_s_ = 0;
  mutable std::unique_ptr<sweep::Image> serial_;
  mutable std::map<std::string, TilingReference> references_;
};

/// The scene JSON of a path, before overrides: a scene file, or for a volume file the scene
/// `parzsweep scene VOLUME` prints (sweep::scene_for_volume). Every command that takes SCENE
/// reads it through here.
nlohmann::json read_scene_or_volume(const std::filesystem::path& path);

/// The image against the serial single-tile render: run.json's "error".
nlohmann::json serial_error_json(const sweep::Image& image, const sweep::Image& serial);
/// Write the image (when `out` is given; PNG over the scene's background or EXR), run.json
/// (when `report_path` is given) and the cost image (when `cost_path` is given: .npy or .exr).
/// All are written in full before any is put in place: a failed report leaves no image
/// behind, and a signal meanwhile leaves none.
void write_render_outputs(const sweep::Image& image, const sweep::Scene& scene, const std::string& out, bool png_alpha,
                          const nlohmann::json& report, const std::string& report_path, const CostImage* cost = nullptr,
                          const std::string& cost_path = {});

/// Write `j` to `path` through a temporary name and rename (nothing half-written).
void write_json_file(const nlohmann::json& j, const std::filesystem::path& path);
/// Fail early, before any work, when `path` cannot be written (missing directory, bad extension).
void check_output_path(const std::filesystem::path& path, const std::vector<std::string>& extensions);

}  // namespace parz::app
