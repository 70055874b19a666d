// Load-balance metrics of one frame, computed from its trace alone (design §5). Pure
// functions of their arguments: thread-safe.
#pragma once
#include <cstdint>
#include <vector>

#include "parz/scheduling/trace.hpp"

namespace parz::analysis {

struct WorkerMetrics {
  double busy_s = 0;  ///< sum of its task durations
  double idle_s = 0;  ///< makespan - busy
  std::uint64_t tasks = 0;
};

struct FrameMetrics {
  int threads = 0;
  double frame_s = 0;     ///< wall time of the frame, preparation included
  double prepare_s = 0;   ///< cost estimates and policy set-up before the workers start
  double makespan_s = 0;  ///< first worker start to last worker end
  double work_s = 0;      ///< sum of task times
  double longest_task_s = 0;
  double lower_bound_s = 0;  ///< max(work / threads, longest indivisible task)
  double efficiency = 0;     ///< work / (threads * makespan)
  double makespan_over_lb = 0;
  double imbalance_max_over_mean = 0;  ///< max busy / mean busy
  double relative_imbalance = 0;       ///< 1 - work / (threads * max busy)
  std::uint64_t tasks = 0, splits = 0, steals = 0, shares = 0;
  sched::Counters counters;  ///< summed over tasks
  std::vector<WorkerMetrics> workers;
};

/// `indivisible_s`: the longest unit the policy could not have split (defaults to the longest
/// task, which is right for policies that never split and conservative for those that do).
FrameMetrics frame_metrics(const sched::Trace& trace, double indivisible_s = -1);

}  // namespace parz::analysis
