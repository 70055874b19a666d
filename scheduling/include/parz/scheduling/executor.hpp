// The executor: runs a policy over a frame's tiles on exactly N worker threads
// (tbb::global_control, then tbb::task_arena(N): N may exceed the cores). A renderer's
// exception cancels the frame; run() waits until every worker has stopped, completes the
// trace, then rethrows it. Nothing is lost or rendered twice when the policy keeps the
// contract of Policy::run; the executor can run the next frame after a failure.
//
// Thread-safety: one frame at a time per executor (run is not reentrant). TBB's
// max_allowed_parallelism is process-wide and the smallest live value wins, so keep one
// executor alive at a time when thread counts differ.
#pragma once
#include <memory>
#include <span>

#include "parz/scheduling/policy.hpp"
#include "parz/scheduling/renderer.hpp"
#include "parz/scheduling/trace.hpp"

namespace parz::sched {

class Executor {
 public:
  /// threads in 1..kMaxThreads; throws UsageError otherwise.
  explicit Executor(int threads);
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  static constexpr int kMaxThreads = 1024;
  int threads() const { return threads_; }
  /// Run the frame clock `scale` times slower than real time (default 1): every time a policy
  /// sees (FrameContext::now, a band rule's elapsed time) and the trace records is real time
  /// divided by `scale`. For emulation, where a renderer sleeps `scale` times a modelled cost:
  /// then time stamps, traces and metrics all read in the model's seconds. Throws
  /// UsageError unless scale > 0. Not thread-safe against a running frame.
  void set_clock_scale(double scale);
  double clock_scale() const { return clock_scale_; }

  /// Render one frame. `trace` is filled in full whether or not the frame fails; on failure
  /// the renderer's exception is rethrown after all workers have stopped.
  void run(Policy& policy, TileRenderer& renderer, std::span<const Rect> tiles, Trace& trace,
           Observer* observer = nullptr);
  Trace run(Policy& policy, TileRenderer& renderer, std::span<const Rect> tiles, Observer* observer = nullptr);

 private:
  struct Impl;
  int threads_;
  double clock_scale_ = 1;
  std::unique_ptr<Impl> impl_;
};

}  // namespace parz::sched
