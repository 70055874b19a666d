// FrameLog and the FrameContext members every context shares (decision records).
#include <algorithm>

#include "parz/scheduling/policy.hpp"

namespace parz::sched {

std::string_view to_string(EventKind k) {
  switch (k) {
    case EventKind::split: return "split";
    case EventKind::steal: return "steal";
    case EventKind::share: return "share";
  }
  return "?";
}

std::vector<IdleSpan> idle_spans(const std::vector<TaskRecord>& tasks, int threads, double begin_s, double end_s) {
  std::vector<std::vector<const TaskRecord*>> by_worker(static_cast<std::size_t>(std::max(threads, 0)));
  for (const auto& t : tasks)
    if (t.worker >= 0 && t.worker < threads) by_worker[static_cast<std::size_t>(t.worker)].push_back(&t);
  std::vector<IdleSpan> idle;
  for (int w = 0; w < threads; ++w) {
    double t = begin_s;
    for (const TaskRecord* task : by_worker[static_cast<std::size_t>(w)]) {
      if (task->start_s > t) idle.push_back({w, t, task->start_s});
      t = std::max(t, task->end_s);
    }
    if (end_s > t) idle.push_back({w, t, end_s});
  }
  return idle;
}

FrameLog::FrameLog(int threads, Observer* observer)
    : threads_(threads), observer_(observer), logs_(static_cast<std::size_t>(threads)) {}

TaskRecord FrameLog::begin_task(int worker, const Rect& assigned, double t_s) {
  WorkerLog& log = logs_[static_cast<std::size_t>(worker)];
  TaskRecord rec;
  rec.worker = worker;
  rec.assigned = assigned;
  rec.id = (static_cast<std::uint64_t>(worker) << 40) | log.next_id++;
  rec.start_s = t_s;
  if (observer_) observer_->on_task_start(worker, rec.id, assigned, t_s);
  return rec;
}

void FrameLog::end_task(const TaskRecord& task) {
  logs_[static_cast<std::size_t>(task.worker)].tasks.push_back(task);
  if (observer_) observer_->on_task_end(task);
}

void FrameLog::event(const Event& e) {
  logs_[static_cast<std::size_t>(e.worker)].events.push_back(e);
  if (observer_) observer_->on_event(e);
}

void FrameLog::finish(Trace& trace, const std::string& policy, double frame_s, double work_begin_s, double work_end_s) {
  trace.policy = policy;
  trace.threads = threads_;
  trace.frame_s = frame_s;
  trace.prepare_s = work_begin_s;
  trace.work_begin_s = work_begin_s;
  trace.work_end_s = work_end_s;
  for (int w = 0; w < threads_; ++w) {
    auto& log = logs_[static_cast<std::size_t>(w)];
    trace.tasks.insert(trace.tasks.end(), log.tasks.begin(), log.tasks.end());
    trace.events.insert(trace.events.end(), log.events.begin(), log.events.end());
  }
  trace.idle = idle_spans(trace.tasks, threads_, work_begin_s, work_end_s);
  std::stable_sort(trace.events.begin(), trace.events.end(),
                   [](const Event& a, const Event& b) { return a.t_s < b.t_s; });
  if (observer_) {
    for (const auto& span : trace.idle) observer_->on_idle(span);
    observer_->on_frame_end(trace);
  }
}

void FrameContext::record_split(int worker, const Rect& remainder) {
  log().event({EventKind::split, worker, -1, remainder, now()});
}
void FrameContext::record_steal(int thief, int victim, const Rect& rect) {
  log().event({EventKind::steal, thief, victim, rect, now()});
}
void FrameContext::record_share(int taker, int giver, const Rect& rect) {
  log().event({EventKind::share, taker, giver, rect, now()});
}

}  // namespace parz::sched
