// The scheduling policy interface (a strategy object) and the frame context the executor
// hands it. A policy is coarse-grained: it decides per task (and per band boundary), never
// per pixel. One frame at a time per policy object; Policy::run is called on one thread.
#pragma once
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "parz/scheduling/rect.hpp"
#include "parz/scheduling/trace.hpp"

namespace parz::sched {

class ParamValues;
struct FrameState;  // executor-private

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

/// What the executor gives a policy for one frame. All members are thread-safe unless noted.
class FrameContext {
 public:
  explicit FrameContext(FrameState& state) : s_(state) {}
  int threads() const;
  std::span<const Rect> tiles() const;
  /// The renderer's cost estimates for tiles(), computed once per frame on first call
  /// (empty when the renderer gives none). Call it from Policy::run before run_workers,
  /// so its time counts as preparation.
  const std::vector<double>& cost_estimates();

  /// Run `loop(worker)` for worker = 0..threads()-1 concurrently inside the executor's
  /// arena and return when all have returned. Call once, from Policy::run.
  void run_workers(const std::function<void(int worker)>& loop);

  /// Render `rect` as one task on `worker` (the caller's worker id), whole or in bands as
  /// `rule` says (no rule: one band). Times and reports the task. Never throws for a
  /// renderer's failure: it records it, cancels the frame and returns failed = true.
  TaskResult run_task(int worker, const Rect& rect, const BandRule& rule = {});

  /// True once the frame has failed; policies stop handing out work.
  bool cancelled() const;
  /// Seconds since the frame began (monotonic). For decisions, not for reporting.
  double now() const;
  /// Wakes policies blocked on their own condition variables when the frame is cancelled.
  void on_cancel(std::function<void()> wake);

  void record_split(int worker, const Rect& remainder);
  void record_steal(int thief, int victim, const Rect& rect);
  void record_share(int taker, int giver, const Rect& rect);

  /// The calling thread's worker id inside the arena (for policies that let TBB place tasks).
  static int current_worker();

 private:
  FrameState& s_;
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  /// The resolved parameters, "key=value,..." (empty when the policy has none).
  virtual std::string params() const { return {}; }
  /// Render every rect of ctx.tiles() exactly once (splitting them as the policy likes), through
  /// ctx.run_task. Must return only when no task is running; must stop handing out work once
  /// ctx.cancelled(). Called on one thread inside the executor's arena.
  virtual void run(FrameContext& ctx) = 0;
};

}  // namespace parz::sched
