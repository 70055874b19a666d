// The trace of one frame, built from the outside: the executor times every task on a
// monotonic clock and reports it to observers; policies never time themselves, they only
// report their decisions (split, steal, share). Times are seconds since the frame began.
#pragma once
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "parz/scheduling/rect.hpp"
#include "parz/scheduling/renderer.hpp"

namespace parz::sched {

using Clock = std::chrono::steady_clock;

struct TaskRecord {
  std::uint64_t id = 0;  ///< unique within the frame, in start order per worker
  int worker = 0;        ///< 0..threads-1
  Rect rect;             ///< the rows actually rendered (a stopped task rendered a prefix)
  Rect assigned;         ///< the rect the task was given
  double start_s = 0, end_s = 0;
  Counters counters;
  bool ok = true;  ///< false when the renderer threw or the frame was cancelled
};

enum class EventKind { split, steal, share };
std::string_view to_string(EventKind k);

/// A policy decision. split: `worker` stopped a task, `rect` is the remainder requeued (one
/// event per requeued piece). steal: `worker` ran a task spawned by `other`. share: `worker`
/// took `rect` from the remaining work of `other`.
struct Event {
  EventKind kind = EventKind::split;
  int worker = 0;
  int other = -1;
  Rect rect;
  double t_s = 0;
};

struct IdleSpan {
  int worker = 0;
  double start_s = 0, end_s = 0;
};

struct Trace {
  std::string policy;
  int threads = 0;
  double frame_s = 0;             ///< wall time of run(), preparation (cost estimates) included
  double prepare_s = 0;           ///< of which: cost estimates and policy set-up before workers start
  double work_begin_s = 0;        ///< workers started (= prepare_s)
  double work_end_s = 0;          ///< last worker returned; makespan = work_end_s - work_begin_s
  std::vector<TaskRecord> tasks;  ///< grouped by worker, in start order within a worker
  std::vector<Event> events;
  std::vector<IdleSpan> idle;  ///< gaps on each worker between frame start, tasks, frame end
  bool failed = false;
  double failure_s = 0;  ///< when the executor saw the failure (tasks never start later)
  std::string failure;   ///< what() of the exception that stopped the frame
  /// The host's wall time from the policy's run() to its workers' start (cost estimates and
  /// planning), in host seconds whatever the trace's clock: prepare_s on a real frame, and
  /// what virtual time (simulated) or the slowed clock (emulated) does not show.
  double setup_host_s = 0;
  /// The host's wall time from the workers' end to the return of the policy's run() (what a
  /// policy keeps of the frame for the next), in host seconds: the other end of the frame that
  /// the makespan does not show.
  double teardown_host_s = 0;
};

/// The gaps on each worker between begin_s, its tasks and end_s: worker by worker, in time
/// order (tasks of one worker must be in start order). What Trace::idle holds.
std::vector<IdleSpan> idle_spans(const std::vector<TaskRecord>& tasks, int threads, double begin_s, double end_s);

/// Receives the frame's events as they happen. Task and decision hooks are called from the
/// worker named in them, concurrently with other workers: an observer must be thread-safe.
/// on_frame_begin/on_frame_end are called on the thread that called Executor::run.
class Observer {
 public:
  virtual ~Observer() = default;
  virtual void on_frame_begin(int threads, std::size_t tiles) {
    (void)threads;
    (void)tiles;
  }
  virtual void on_task_start(int worker, std::uint64_t id, const Rect& assigned, double t_s) {
    (void)worker;
    (void)id;
    (void)assigned;
    (void)t_s;
  }
  virtual void on_task_end(const TaskRecord& task) { (void)task; }
  virtual void on_event(const Event& event) { (void)event; }
  virtual void on_idle(const IdleSpan& span) { (void)span; }
  virtual void on_frame_end(const Trace& trace) { (void)trace; }
};

}  // namespace parz::sched
