// run.json built from a frame's trace and metrics: the record every command (render, simulate,
// the MPI engine, sweeps), Python and any other renderer writes, and the report reads. Keys
// are extended, never renamed. Pure functions: thread-safe.
#pragma once
#include <nlohmann/json.hpp>

#include "parz/analysis/metrics.hpp"
#include "parz/scheduling/policy.hpp"
#include "parz/scheduling/rect.hpp"
#include "parz/scheduling/trace.hpp"

namespace parz::analysis {

/// frame_s, prepare_s, makespan_s, work_s, lower_bound_s, efficiency, makespan_over_lb,
/// imbalance_max_over_mean, relative_imbalance, workers[], tasks[], counters, and event counts.
/// `extra_prepare_s` is per-frame set-up done before the executor ran (e.g. the kernel's
/// frame plan): it is added to frame_s and prepare_s.
nlohmann::json frame_json(const sched::Trace& trace, const FrameMetrics& m, double extra_prepare_s = 0);

nlohmann::json counters_json(const sched::Counters& c);

/// What a run was, beside its trace: the keys the report groups and labels runs by.
struct RunContext {
  std::string mode = "real";  ///< "real", "simulated" or "emulated"
  std::string scene;          ///< what was rendered (a scene file, "mandelbrot", ...)
  int width = 0, height = 0;  ///< the image
  sched::TileSpec tiles;      ///< the tiling asked for
  std::size_t tile_count = 0;
};

/// The run record: frame_json's keys and mode, scene, policy, params, threads (the trace's),
/// tiles (TileSpec::str()), tile_count and image {width, height}: every key the report
/// needs (report_keys) to group, label and compare a run.
nlohmann::json run_record(const sched::Trace& trace, const sched::Policy& policy, const RunContext& context,
                          double extra_prepare_s = 0);

/// The keys a run record must have for the report to place it (run_record writes them all);
/// a record without one is still drawn, but labelled "?" where the key would go, and the
/// report says which key its runs lack.
const std::vector<std::string>& report_keys();

}  // namespace parz::analysis
