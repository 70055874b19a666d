#include "parz/analysis/metrics.hpp"

#include <algorithm>

namespace parz::analysis {

FrameMetrics frame_metrics(const sched::Trace& trace, double indivisible_s) {
  FrameMetrics m;
  m.threads = trace.threads;
  m.frame_s = trace.frame_s;
  m.prepare_s = trace.prepare_s;
  m.makespan_s = trace.work_end_s - trace.work_begin_s;
  m.workers.resize(static_cast<std::size_t>(std::max(trace.threads, 0)));
  for (const auto& t : trace.tasks) {
    const double d = t.end_s - t.start_s;
    m.work_s += d;
    m.longest_task_s = std::max(m.longest_task_s, d);
    m.counters += t.counters;
    ++m.tasks;
    if (t.worker >= 0 && t.worker < trace.threads) {
      auto& w = m.workers[static_cast<std::size_t>(t.worker)];
      w.busy_s += d;
      ++w.tasks;
    }
  }
  for (const auto& e : trace.events) {
    m.splits += e.kind == sched::EventKind::split;
    m.steals += e.kind == sched::EventKind::steal;
    m.shares += e.kind == sched::EventKind::share;
  }
  double max_busy = 0;
  for (auto& w : m.workers) {
    w.idle_s = std::max(0.0, m.makespan_s - w.busy_s);
    max_busy = std::max(max_busy, w.busy_s);
  }
  const double p = std::max(trace.threads, 1);
  const double unit = indivisible_s >= 0 ? indivisible_s : m.longest_task_s;
  m.lower_bound_s = std::max(m.work_s / p, unit);
  m.efficiency = m.makespan_s > 0 ? m.work_s / (p * m.makespan_s) : 1.0;
  m.makespan_over_lb = m.lower_bound_s > 0 ? m.makespan_s / m.lower_bound_s : 1.0;
  const double mean_busy = m.work_s / p;
  m.imbalance_max_over_mean = mean_busy > 0 ? max_busy / mean_busy : 1.0;
  m.relative_imbalance = max_busy > 0 ? 1.0 - m.work_s / (p * max_busy) : 0.0;
  return m;
}

}  // namespace parz::analysis
