// A frame's cost profile and the cost model fitted on it (design §5): what any rect of that
// frame costs on one thread, so that any tiling and any row split can be priced without
// rendering again. Renderer-independent: a profile is measured through the TileRenderer
// interface (profile.hpp) and read back from JSON. Immutable once built: thread-safe reads.
//
// The model (docs/simulator.md): a renderer sweeps a rect in blocks of at most `block`
// pixels a side (0: in one piece). A block whose shaft holds no point still clears and writes
// its pixels, and near the data its shaft's set-up walks bricks that hold no point of the
// block. It costs
//   empty_call + empty_per_pixel * pixels(b) + empty_per_row * rows(b) + empty_excess * excess(b)
// where excess(b) is what the finest grid's cells without a point under b cost above that
// grid's median empty cell (area-weighted: nothing far from the data). Each pixel row of a
// block is a run of output lines of its own, so a narrow block pays more per pixel than a
// wide one (rows(b): its height). empty_call, empty_per_pixel and empty_per_row are shared
// by all sizes; empty_excess, the part of the cells' excess a
// block of that size pays (cells of one block share its walk of a brick), is per calibration
// size, interpolated as the other coefficients are. They are fitted on every calibration
// rect without a point, by least squares on relative error (non-negative). Any other block b
// costs
//   per_call + per_point * points(b) + per_fragment * fragments(b) + per_segment * segments(b)
//     + per_excess * excess(b)
// (the last term: a block with a few points near the edge of the data pays the same walk of
// bricks as its empty neighbours, which no count of its own sees)
// with coefficients that depend on the block's size: its pixels (per_call; within one grid
// the pixel count is nearly constant, so a separate per-pixel term could not be told apart
// from it) and its working set (pixel state and fragments stay in L1 for small blocks, not
// for large ones). They are fitted by least
// squares (non-negative) on calibration grids of a few tile sizes measured with their
// counters, and interpolated in log2 of the block side between them. points(b), the
// vertices its shaft sweeps, grows with the block's perimeter (points shared by neighbouring
// blocks are paid twice: the redundant work of splitting); it comes from the renderer's point
// density (its estimate_costs on single pixels) summed over b grown by `margin` pixels on
// each side (a vertex's footprint). fragments(b) and segments(b) are additive over pixels
// and come from the finest calibration grid, area-weighted.
//
// Bands. A task a banded policy renders as row bands costs, per band, either what that band
// costs as a rect of its own (a renderer whose render_bands is the default: each band sets
// up again), or, when the renderer's bands share their task's set-up (`shared_bands`, the
// kernel's shared shaft), what the band adds to the rows above it in its task: the price of
// the task's rows down to the band's end less the price of those down to its start, so
// that a task's bands add up to the task as one rect, plus, for each band after the first,
// a measured fixed cost (band_call_s) and a measured fraction of a row's worth of the task
// (band_rows_repeated, measured at band heights of 1, 4 and 16 rows). Which of the two a
// renderer does is measured (measure_profile), not declared.
//
// That is the density model, the kernel's shape. Two others need nothing of a renderer but
// its measured times (docs/simulator.md "Choosing the model"):
//   additive: a block costs cell_call_s plus, for each finest-grid cell under it, that cell's
//     measured time less cell_call_s, times the share of the cell the block covers (per-pixel
//     work: a ray caster, a fractal, a renderer that sleeps). The share is by area, or, for a
//     renderer without estimates, whose cells' rows were timed one by one (row_time_s), by
//     the rows' times down the cell and by area across it;
//   hybrid: the same, but a cell's time is shared out inside it by the renderer's own
//     estimates (its estimate_costs on single pixels), by area where they are all 0.
// cell_call_s, what each call costs whatever it holds, is fitted on the coarser grids (a rect
// of k cells costs the cells' sum less (k - 1) calls). No model reads the estimates' units: the
// density model fits its seconds per point on measured times, the hybrid uses only their
// shares inside a cell. Which model a profile uses is chosen on probes it was not fitted on
// (Profile::probes: tiles of another size, whole and in thin bands): each candidate's error
// there, the lowest kept. Without probes (profiles from before them), the density model when
// the renderer gives estimates and counts points, the additive one otherwise.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "parz/analysis/sync_model.hpp"
#include "parz/scheduling/rect.hpp"
#include "parz/scheduling/renderer.hpp"

namespace parz::analysis {

/// How well the model reproduces what it was fitted on (relative error |pred - t| / t).
struct FitError {
  double median_rel = 0, p90_rel = 0, max_rel = 0;
  double r2 = 0;  ///< coefficient of determination
  std::size_t samples = 0;
};

/// The goal a model's error on work it was not fitted on is held to (docs/simulator.md): per
/// tiling, the median relative task error at most 10% and the 90th percentile at most 25%.
inline constexpr double kValidationMedianLimit = 0.10, kValidationP90Limit = 0.25;

/// The cost model's forms (see the top of this file).
enum class ModelKind { density, additive, hybrid };
const char* model_name(ModelKind kind);

/// A held-out measurement: `task` rendered whole (band_rows 0) or through render_bands in
/// bands of band_rows rows, as a banded policy renders it; best of the profile's passes.
struct Probe {
  sched::Rect task;
  int band_rows = 0;
  double time_s = 0;
};

/// One candidate model's error on the probes, per group (whole tiles; bands of each height).
struct CandidateError {
  ModelKind kind = ModelKind::density;
  double margin = 0;  ///< the density model's point margin this error was measured at
  struct Group {
    std::string name;
    std::size_t tasks = 0;
    double median_rel = 0, p90_rel = 0;
  };
  std::vector<Group> groups;
  /// max over the groups of max(median / kValidationMedianLimit, p90 / kValidationP90Limit):
  /// at most 1 meets the goal; the candidate with the lowest is chosen.
  double score = 0;
};

/// A linear model for blocks of one size (coefficients in seconds per unit).
struct SizeModel {
  int size = 0;  ///< calibration tile side in pixels
  double per_call = 0, per_point = 0, per_fragment = 0, per_segment = 0;
  double per_excess = 0;  ///< seconds per second of excess(b) (see above)
  double empty = 0;       ///< the median time of the grid's rects with no point (reported only)
  /// Seconds a block of this size without a point pays per second of excess(b) (see above).
  double empty_excess = 0;
  FitError fit;  ///< on that grid's rects with points
};

/// One calibration grid: the frame cut into size x size tiles (ragged at the edges, row-major,
/// as make_tiles by pixel size), each rendered alone, timed (best of the passes), with counters.
struct Calibration {
  int size = 0;
  std::vector<double> time_s;
  std::vector<sched::Counters> counters;
};

/// The q-quantile (0..1, nearest rank) of `v`; 0 when empty.
double quantile(std::vector<double> v, double q);

class Profile {
 public:
  // --- what was measured (filled by measure_profile or from_json) ---
  std::string source;  ///< scene or renderer it was measured on
  int width = 0, height = 0;
  int block = 0;  ///< the renderer sweeps rects in blocks of at most this side (0: whole)
  /// Calibration grids, finest first; the finest also gives the per-pixel counters.
  std::vector<Calibration> calibration;
  std::vector<double> density;  ///< points per pixel (width*height), or empty
  /// A renderer without estimates: each finest cell's pixel rows rendered alone (cell width x
  /// 1 row), fastest of the passes, row-major by pixel row then cell column (cols x height);
  /// they share a cell's time among its rows (the additive model). Empty otherwise.
  std::vector<double> row_time_s;
  double task_overhead_s = 0;  ///< framework time per task outside the renderer (executor, policy)
  /// The executor's start and wake-up costs on the machine measured on (sync_model.hpp); the
  /// simulator charges them. Not measured (older profiles): nothing charged.
  SyncModel sync;
  /// The renderer's bands of one task share its set-up (see the top of this file), and the
  /// measurement that decided it: tiles in 4-row bands through render_bands against the
  /// same tiles whole and as separate band rects (seconds; 0 when not measured).
  bool shared_bands = false;
  struct BandCheck {
    double whole_s = 0, banded_s = 0, separate_s = 0;
    int tiles = 0, rows = 0;
    int bands = 0;  ///< bands those tiles were rendered in
  } band_check;
  /// With shared_bands: what each band after a task's first costs beyond its share of the
  /// task, in rows' worth of that task's work (the kernel repeats the face-level work of the
  /// faces that reach over a band's edge). It depends on the band's height in a way no count
  /// predicts (the kernel, 56-px tiles: 0.1-0.3 rows at 1 and 4 rows, 0.1-1.3 at 16), so it
  /// is measured on band_check's tiles at each height: (banded - whole - band_call_s per extra
  /// band) / sum over the tiles of (bands - 1) * whole / rows, never below 0.
  struct BandRepeat {
    int rows = 0;         ///< band height
    double banded_s = 0;  ///< the tiles in bands of that height through render_bands
    int bands = 0;
    double rows_repeated = 0;
  };
  std::vector<BandRepeat> band_repeats;  ///< increasing rows; set by measure_profile / from_json
  /// With shared_bands: seconds each band after a task's first costs in itself, whatever it
  /// holds (the renderer's hand-over between bands), measured on the largest grid's 16
  /// cheapest tiles in 1-row bands against the same tiles whole; band_repeats are net of it.
  double band_call_s = 0;
  /// band_repeats interpolated in log2 of the band's height (the ends held beyond them); 0 without.
  double band_rows_repeated(int rows) const;
  double measure_s = 0;  ///< wall time the measurement took
  /// The model's error on tilings it was not fitted on, as `profile --validate` measured it
  /// (read from the profile file's "validation"; not measured: `measured` false).
  struct HeldOut {
    bool measured = false;
    std::size_t tilings = 0;
    double worst_median_rel = 0, worst_p90_rel = 0;  ///< over the tilings
    std::string warning;  ///< profile --validate's warning line, when a tiling missed the goal
  } held_out;
  /// Held-out probes (measure_profile): never fitted on, they choose the model; empty in
  /// profiles from before them.
  std::vector<Probe> probes;

  // --- fitted by fit_model() ---
  ModelKind kind = ModelKind::density;  ///< the model predictions use
  /// Each candidate's error on the probes, the chosen one among them (empty without probes).
  std::vector<CandidateError> candidates;
  /// The chosen candidate's probe error, or nullptr without probes.
  const CandidateError* chosen() const;
  /// Empty when the model's error on held-out work (the probes, and profile --validate's
  /// tilings when it ran) is within the goal; else one line saying where it is not.
  std::string model_warning() const;
  double cell_call_s = 0;  ///< the additive and hybrid models' cost of a call (see above)
  /// Pixels a block grows by when counting points (density model): fitted on the counted
  /// points, then bounded by the probes: the margin at or below it whose probe error is least,
  /// so that a margin fitted to counts cannot price thin bands as taller rects.
  double margin = 0;
  std::vector<SizeModel> models;  ///< one per calibration grid
  /// Blocks without a point: seconds per block and per pixel (see above).
  double empty_call = 0, empty_per_pixel = 0, empty_per_row = 0;
  FitError empty_fit;  ///< that model on the calibration rects without a point
  FitError fit;        ///< the whole model on every calibration rect

  /// The rects of a calibration grid of side `size`.
  std::vector<sched::Rect> grid(int size) const;
  /// Fit margin and models. Call after filling the measured fields; throws
  /// InputError when they are inconsistent.
  void fit_model();

  /// Predicted single-thread seconds to render `rect` as one task (blocks, points, pixels).
  double predict_s(const sched::Rect& rect) const;
  /// Predicted counters of `rect` (points per block, as the renderer counts them).
  sched::Counters predict_counters(const sched::Rect& rect) const;
  /// Predicted seconds and counters of rows [y0, y1) of `task`, rendered as a band after
  /// rows [task.y0, y0) of the same task (see Bands above).
  double predict_band_s(const sched::Rect& task, int y0, int y1) const;
  sched::Counters predict_band_counters(const sched::Rect& task, int y0, int y1) const;
  /// Points that project into each rect (what the renderer's estimate_costs would say).
  std::vector<double> estimate_points(std::span<const sched::Rect> rects) const;
  /// The blocks the renderer sweeps `rect` in.
  std::vector<sched::Rect> blocks(const sched::Rect& rect) const;

  nlohmann::json to_json() const;
  /// Throws InputError "`source`: profile: KEY ..." naming the key of a malformed profile
  /// (no "`source`: " when `source` is empty).
  static Profile from_json(const nlohmann::json& j, const std::string& source = "");

 private:
  // summed-area tables ((w+1) x (h+1)): point density over pixels; counters over fine cells
  std::vector<double> sat_density_, sat_frag_, sat_seg_, sat_et_, sat_time_, sat_excess_;
  std::vector<double> sat_cells_;   ///< 1 per fine cell: a rect's cells, fractional at its edges
  std::vector<double> sat_hybrid_;  ///< per pixel: its cell's time less a call, shared by the estimates
  std::vector<double> sat_rows_;    ///< per pixel: the same shared by row_time_s down the cell (additive)
  int cell_ = 1, cols_ = 0, rows_ = 0;
  double faces_per_point_ = 0;
  double sum_density(double x0, double y0, double x1, double y1) const;
  double sum_cells(const std::vector<double>& sat, const sched::Rect& r) const;
  double points_of_block(const sched::Rect& b) const;
  double excess_of(const sched::Rect& b) const;  ///< excess(b) (see the top of this file)
  /// An empty block's price without its excess: empty_call + per pixel + per row.
  double empty_base_s(const sched::Rect& b) const;
  double block_s(const sched::Rect& b) const;
  double cell_block_s(const sched::Rect& b) const;  ///< a block under the additive or hybrid model
  void build_tables();
  void build_share_tables();
  void fit_empty_model();
  void fit_cell_call();
  void choose_model();
  CandidateError probe_error(ModelKind kind) const;
};

}  // namespace parz::analysis
