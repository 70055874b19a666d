// run.json pieces built from a frame's trace and metrics (keys fixed by the CLI issue;
// later analysis work extends, never renames them). Pure functions: thread-safe.
#pragma once
#include <nlohmann/json.hpp>

#include "parz/analysis/metrics.hpp"
#include "parz/scheduling/trace.hpp"

namespace parz::analysis {

/// frame_s, prepare_s, makespan_s, work_s, lower_bound_s, efficiency, makespan_over_lb,
/// imbalance_max_over_mean, relative_imbalance, workers[], tasks[], counters, and event counts.
/// `extra_prepare_s` is per-frame set-up done before the executor ran (e.g. the kernel's
/// frame plan): it is added to frame_s and prepare_s.
nlohmann::json frame_json(const sched::Trace& trace, const FrameMetrics& m, double extra_prepare_s = 0);

nlohmann::json counters_json(const sched::Counters& c);

}  // namespace parz::analysis
