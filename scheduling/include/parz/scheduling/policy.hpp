// The scheduling policy interface (a strategy object) and the frame context it runs in. A
// policy is coarse-grained: it decides per task (and per band boundary), never per pixel.
// One frame at a time per policy object; Policy::run is called on one thread.
//
// FrameContext is abstract: the executor gives a policy a context on real threads and a real
// clock; the simulator (parz::analysis) gives it one whose clock is virtual and whose
// run_task charges a cost model. A policy written only against FrameContext runs unchanged
// under both, so every place a policy waits or hands work to another thread goes through the
// context: wait()/notify_all() instead of its own condition variable, spawn()/wait_spawned()
// instead of its own task group. Mutexes of the policy's own are fine as long as none is held
// across run_task, wait or spawn.
#pragma once
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "parz/scheduling/rect.hpp"
#include "parz/scheduling/trace.hpp"

namespace parz::sched {

/// Outcome of FrameContext::run_task.
struct TaskResult {
  Rect done;            ///< rows rendered: [assigned.y0, stopped_at)
  int stopped_at = 0;   ///< first row not rendered (assigned.y1 when complete)
  bool failed = false;  ///< the renderer threw (the frame is being cancelled)
  bool complete(const Rect& assigned) const { return !failed && stopped_at >= assigned.y1; }
};

/// Decides, before each band, how far the task may render: given the next row to render and
/// the seconds since the task started, return the end row of the next band (clamped to the
/// task's rect), or a value <= next_row to stop the task there. Called on the task's worker.
using BandRule = std::function<int(int next_row, double task_elapsed_s)>;

/// Per-worker logs of one frame's tasks and decisions, and the observer that hears them. Each
/// worker appends only to its own log (no lock); finish() runs after all workers stopped.
class FrameLog {
 public:
  FrameLog(int threads, Observer* observer);
  /// A task starts on `worker` at `t_s`: gives it its id and tells the observer.
  TaskRecord begin_task(int worker, const Rect& assigned, double t_s);
  /// The task has ended (rect, end_s, counters, ok filled in).
  void end_task(const TaskRecord& task);
  void event(const Event& e);
  /// Build the frame's trace (the caller sets its failure fields first): tasks grouped by
  /// worker, events by time, idle spans from the gaps between work_begin_s and work_end_s;
  /// then on_idle and on_frame_end.
  void finish(Trace& trace, const std::string& policy, double frame_s, double work_begin_s, double work_end_s);
  Observer* observer() const { return observer_; }

 private:
  struct alignas(64) WorkerLog {
    std::vector<TaskRecord> tasks;
    std::vector<Event> events;
    std::uint64_t next_id = 0;
  };
  int threads_;
  Observer* observer_;
  std::vector<WorkerLog> logs_;
};

/// What a policy gets for one frame. All members are thread-safe unless noted; `worker`
/// arguments are the calling worker's id (0..threads()-1).
class FrameContext {
 public:
  virtual ~FrameContext() = default;
  virtual int threads() const = 0;
  virtual std::span<const Rect> tiles() const = 0;
  /// The renderer's cost estimates for tiles(), computed once per frame on first call
  /// (empty when the renderer gives none). Call it from Policy::run before run_workers,
  /// so its time counts as preparation.
  virtual const std::vector<double>& cost_estimates() = 0;

  /// Run `loop(worker)` for worker = 0..threads()-1 concurrently and return when all have
  /// returned and every spawned task has finished. Call once, from Policy::run.
  virtual void run_workers(const std::function<void(int worker)>& loop) = 0;

  /// Render `rect` as one task on `worker`, whole or in bands as `rule` says (no rule: one
  /// band). Times and reports the task. Never throws for a renderer's failure: it records
  /// it, cancels the frame and returns failed = true.
  virtual TaskResult run_task(int worker, const Rect& rect, const BandRule& rule) = 0;
  TaskResult run_task(int worker, const Rect& rect) { return run_task(worker, rect, BandRule{}); }

  /// True once the frame has failed; policies stop handing out work.
  virtual bool cancelled() const = 0;
  /// Seconds since the frame began, as the calling worker sees it (virtual under simulation).
  /// For decisions, not for reporting.
  virtual double now() const = 0;

  /// Block until `ready()` holds or the frame is cancelled. `lock` holds the policy's mutex
  /// that guards what `ready` reads; it is released while blocked, as with a condition
  /// variable. Whoever changes that state calls notify_all() (with or without the lock).
  virtual void wait(std::unique_lock<std::mutex>& lock, const std::function<bool()>& ready) = 0;
  /// Wake every worker blocked in wait() to re-check its condition.
  virtual void notify_all() = 0;

  /// Hand `task` to the framework's work-stealing pool: it runs later on some worker (the
  /// spawner's own, newest first, or an idle thief's, oldest first), which it is given.
  /// Callable from any worker, inside spawned tasks too.
  virtual void spawn(int worker, std::function<void(int worker)> task) = 0;
  /// Run and steal spawned tasks until every task spawned in this frame has finished.
  virtual void wait_spawned(int worker) = 0;

  void record_split(int worker, const Rect& remainder);
  void record_steal(int thief, int victim, const Rect& rect);
  void record_share(int taker, int giver, const Rect& rect);

 protected:
  virtual FrameLog& log() = 0;
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  /// The resolved parameters, "key=value,..." (empty when the policy has none).
  virtual std::string params() const { return {}; }
  /// Render every rect of ctx.tiles() exactly once (splitting them as the policy likes), through
  /// ctx.run_task. Must return only when no task is running; must stop handing out work once
  /// ctx.cancelled(). Called on one thread.
  virtual void run(FrameContext& ctx) = 0;
};

}  // namespace parz::sched
