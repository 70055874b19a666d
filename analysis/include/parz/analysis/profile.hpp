// Measuring a cost profile through the TileRenderer interface, and checking its model on
// tilings it was not fitted on. Works for any renderer; the kernel adds its point density
// through estimate_costs. Runs on the calling thread only (single-thread costs).
#pragma once
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "parz/analysis/cost_model.hpp"
#include "parz/scheduling/renderer.hpp"
#include "parz/scheduling/trace.hpp"

namespace parz::analysis {

struct ProfileOptions {
  /// Calibration tile sides in pixels, increasing; the first is the fine cell. The defaults
  /// stay off the validation tilings' sizes on a 512 image (16, 32, 64, 128 px).
  std::vector<int> sizes = {8, 24, 56};
  int block = 0;   ///< the renderer's own block size (rects larger are swept in blocks), 0: none
  int repeat = 2;  ///< render each grid this many times, keep each rect's fastest
  /// The held-out probes' tile side (Profile::probes); 0: between the two largest sizes, off
  /// every calibration size; < 0: no probes (the model is then not chosen, see cost_model.hpp).
  int probe_size = 0;
  /// Called after each grid pass (done, total): for a progress line.
  std::function<void(int, int)> progress;
};

/// Render every rect of each calibration grid of a width x height frame, timed, with its
/// counters; ask the renderer for a point density (estimate_costs on single pixels); measure
/// whether its bands share their task's set-up (Profile::shared_bands); fit.
Profile measure_profile(sched::TileRenderer& renderer, int width, int height, const ProfileOptions& options);

/// A profile from a per-pixel cost image, for a renderer known only by what each pixel cost
/// (any renderer's timing image, a path tracer's, a sleeping renderer's field): row-major
/// width x height seconds, finite and >= 0, at most kMaxCostImagePixels. The additive model on
/// cells of one pixel: a rect costs the sum of its pixels, and each task `per_task_s` more
/// (the framework's and the renderer's per-call cost; Profile::task_overhead_s). Throws
/// InputError "`source`: ..." naming the first bad pixel, or the size.
Profile profile_from_costs(int width, int height, std::span<const double> seconds, double per_task_s,
                           const std::string& source = "cost image");
inline constexpr std::size_t kMaxCostImagePixels = std::size_t{1} << 22;  ///< 2048 x 2048

/// The other end: a frame's per-pixel cost image from its trace. Each task's time (end_s -
/// start_s, the framework's share of it included) is spread over the pixels of the rect it
/// rendered in proportion to `weights` (width x height per-pixel work estimates, e.g. the
/// renderer's estimate_costs on one-pixel rects), and evenly where there are none or the
/// rect's weights sum to 0. The image sums to the tasks' total time; profile_from_costs
/// reads it back (with a per-task cost of 0, it prices each whole task of the frame's tiling
/// at its measured time). UsageError for a bad size or weights of the wrong length.
std::vector<double> cost_image_from_trace(const sched::Trace& trace, int width, int height,
                                          std::span<const double> weights = {});

/// Seconds the framework spends per task outside the renderer (run_task's bookkeeping and a
/// policy's hand-out), measured with a renderer that does nothing, on one thread.
double measure_task_overhead(int tasks = 20000);

/// One tiling of the validation: its rects rendered one at a time, predicted against measured.
struct ValidationCase {
  std::string name;  ///< "8x8", "64x64px", "8x8 bands of 4 rows"
  std::vector<sched::Rect> rects;
  /// > 0: each rect is a task rendered in bands of this many rows through render_bands (as a
  /// banded policy does), priced band by band (Profile::predict_band_s).
  int band_rows = 0;
};
struct ValidationResult {
  std::string name;
  std::size_t tasks = 0;
  double median_rel = 0, p90_rel = 0, max_rel = 0;  ///< over tasks
  /// Over the work: the error of the task that holds the median (90th percentile) second of
  /// measured time, so that the many near-empty tasks of a sparse scene do not hide the rest.
  double work_median_rel = 0, work_p90_rel = 0;
  double measured_total_s = 0, predicted_total_s = 0;
  std::vector<sched::Rect> rects;
  std::vector<double> measured_s, predicted_s;
};

/// The validation tilings of docs/simulator.md for a width x height image: 4x4, 8x8, 16x16,
/// 32x32 tiles, 64x64-pixel tiles, and 8x8 tiles rendered in bands of 1, 4 and 16 rows.
std::vector<ValidationCase> validation_cases(int width, int height);

/// Render each case's rects (best of `repeat`) and compare with the profile's predictions.
std::vector<ValidationResult> validate_profile(const Profile& profile, sched::TileRenderer& renderer,
                                               const std::vector<ValidationCase>& cases, int repeat = 2);

/// One warning line naming every tiling past the limits, with what to do; empty when all
/// are within them.
std::string validation_warning(const std::vector<ValidationResult>& results);

}  // namespace parz::analysis
