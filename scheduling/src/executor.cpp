// Executor and its FrameContext on real threads. Each worker logs its own tasks and decisions
// into its own buffer (FrameLog, no lock on the hot path); the failure record is the only
// shared mutable state of ours and has its own mutex. The arena is created once per executor
// and reused frame after frame.
#include "parz/scheduling/executor.hpp"

#include <tbb/global_control.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include "parz/base/error.hpp"
#include "parz/scheduling/threads.hpp"
#include "parz/scheduling/tsan.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>

namespace parz::sched {
namespace {

class ExecutorContext final : public FrameContext {
 public:
  ExecutorContext(int threads, std::span<const Rect> tiles, TileRenderer& renderer, Observer* observer,
                  double clock_scale)
      : threads_(threads),
        tiles_(tiles),
        renderer_(renderer),
        log_(threads, observer),
        t0_(Clock::now()),
        inv_scale_(1 / clock_scale) {}

  int threads() const override { return threads_; }
  std::span<const Rect> tiles() const override { return tiles_; }
  bool cancelled() const override { return cancelled_.load(std::memory_order_seq_cst); }
  double now() const override { return std::chrono::duration<double>(Clock::now() - t0_).count() * inv_scale_; }

  const std::vector<double>& cost_estimates() override {
    if (!costs_ready_) {
      costs_ = renderer_.estimate_costs(tiles_);
      PARZ_CHECK(costs_.empty() || costs_.size() == tiles_.size(),
                 "TileRenderer::estimate_costs returned " + std::to_string(costs_.size()) + " estimates for " +
                     std::to_string(tiles_.size()) + " rects");
      costs_ready_ = true;
    }
    return costs_;
  }

  void run_workers(const std::function<void(int)>& loop) override {
    PARZ_CHECK(!workers_started_, "FrameContext::run_workers called twice in one frame");
    workers_started_ = true;
    work_begin_s_ = now();
    auto guarded = [&](int w) {
      try {
        loop(w);
      } catch (...) {
        fail(std::current_exception());
      }
    };
    tbb::task_group tg;
    for (int w = 1; w < threads_; ++w) {
      tsan::release();
      tg.run(tsan::Handoff([&guarded, w] { guarded(w); }));
    }
    guarded(0);
    tg.wait();
    tsan::acquire();
    wait_spawned(0);  // tasks a policy spawned but did not wait for
    work_end_s_ = now();
  }

  TaskResult run_task(int worker, const Rect& rect, const BandRule& rule) override;

  void wait(std::unique_lock<std::mutex>& lock, const std::function<bool()>& ready) override {
    // A notifier changes the state under the policy's mutex, which the waiter holds while it
    // checks `ready`, and condition_variable_any takes its own mutex before releasing that
    // one: no wake-up is lost. The cancel flag is set without the policy's mutex, so a
    // waiter also re-checks it on a short timeout.
    while (!(cancelled() || ready())) cv_.wait_for(lock, std::chrono::milliseconds(10));
  }
  void notify_all() override { cv_.notify_all(); }

  void spawn(int worker, std::function<void(int)> task) override {
    (void)worker;
    tsan::release();
    spawned_->run(tsan::Handoff([this, task = std::move(task)] {
      const int i = tbb::this_task_arena::current_thread_index();
      try {
        task(i < 0 ? 0 : i);
      } catch (...) {
        fail(std::current_exception());
      }
    }));
  }
  void wait_spawned(int worker) override {
    (void)worker;
    spawned_->wait();
    tsan::acquire();
  }

  void fail(std::exception_ptr e) {
    {
      std::lock_guard lock(fail_mu_);
      if (failure_) return;
      failure_ = e;
      try {
        std::rethrow_exception(e);
      } catch (const std::exception& ex) {
        failure_what_ = ex.what();
      } catch (...) {
        failure_what_ = "unknown exception";
      }
      cancelled_.store(true, std::memory_order_seq_cst);
      failure_s_ = now();  // after the flag: a task whose start is later than this never renders
    }
    notify_all();
  }

  /// After Policy::run returned: the trace, then the renderer's exception if one stopped the frame.
  void finish(Trace& trace, const std::string& policy) {
    const double end = now();
    if (work_begin_s_ < 0) work_begin_s_ = work_end_s_ = end;  // policy ran no workers (no tiles)
    trace = Trace{};
    if (failure_) {
      trace.failed = true;
      trace.failure_s = failure_s_;
      trace.failure = failure_what_;
    }
    log_.finish(trace, policy, end, work_begin_s_, work_end_s_);
    if (failure_) std::rethrow_exception(failure_);
  }

 protected:
  FrameLog& log() override { return log_; }

 private:
  int threads_;
  std::span<const Rect> tiles_;
  TileRenderer& renderer_;
  FrameLog log_;
  Clock::time_point t0_;
  double inv_scale_;  // frame seconds per real second (Executor::set_clock_scale)

  std::atomic<bool> cancelled_{false};
  std::mutex fail_mu_;  // guards failure_, failure_s_, failure_what_
  std::exception_ptr failure_;
  double failure_s_ = 0;
  std::string failure_what_;
  std::condition_variable_any cv_;
  // behind a pointer: ~task_group may throw (it checks that wait() ran), ~FrameContext may not
  std::unique_ptr<tbb::task_group> spawned_ = std::make_unique<tbb::task_group>();

  bool costs_ready_ = false;  // touched only by the thread in Policy::run, before run_workers
  std::vector<double> costs_;
  bool workers_started_ = false;
  double work_begin_s_ = -1, work_end_s_ = -1;
};

class TaskBands final : public BandSource {
 public:
  TaskBands(ExecutorContext& s, const Rect& rect, const BandRule& rule, double start_s)
      : s_(s), rect_(rect), rule_(rule), start_s_(start_s), cursor_(rect.y0), finished_(rect.y0) {}
  std::optional<Rect> next_band() override {
    finished_ = cursor_;  // the renderer asks for the next band only after finishing the last
    if (s_.cancelled() || cursor_ >= rect_.y1) return std::nullopt;
    int end = rect_.y1;
    if (rule_) end = std::min(rule_(cursor_, s_.now() - start_s_), rect_.y1);
    if (end <= cursor_) return std::nullopt;
    const Rect band = rect_.rows(cursor_, end);
    cursor_ = end;
    return band;
  }
  int cursor() const { return cursor_; }
  int finished() const { return finished_; }

 private:
  ExecutorContext& s_;
  const Rect& rect_;
  const BandRule& rule_;
  double start_s_;
  int cursor_, finished_;
};

TaskResult ExecutorContext::run_task(int worker, const Rect& rect, const BandRule& rule) {
  PARZ_CHECK(worker >= 0 && worker < threads_,
             "run_task: worker " + std::to_string(worker) + " outside 0.." + std::to_string(threads_ - 1));
  TaskRecord rec = log_.begin_task(worker, rect, now());
  TaskBands bands(*this, rect, rule, rec.start_s);
  bool failed = false;
  int done_to = rect.y0;
  if (!rect.empty()) {
    try {
      rec.counters = renderer_.render_bands(rect, bands);
      done_to = bands.cursor();
    } catch (...) {
      failed = true;
      done_to = bands.finished();
      fail(std::current_exception());
    }
  } else {
    done_to = rect.y1;
  }
  rec.rect = rect.rows(rect.y0, std::max(done_to, rect.y0));
  rec.end_s = now();
  rec.ok = !failed;
  log_.end_task(rec);
  return {rec.rect, done_to, failed};
}

}  // namespace

struct Executor::Impl {
  explicit Impl(int n) : control(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(n)), arena(n) {}
  tbb::global_control control;  // first: lets the arena have n threads even beyond the cores
  tbb::task_arena arena;
};

Executor::Executor(int threads) : threads_(threads) {
  if (threads < 1 || threads > kMaxThreads)
    throw UsageError("threads must be in 1.." + std::to_string(kMaxThreads) + ", got " + std::to_string(threads));
  // TBB aborts the process when it cannot start a worker: check first that the system will
  // start them all (at TBB's stack size), and say which limit stands in the way if not
  const auto stack = tbb::global_control::active_value(tbb::global_control::thread_stack_size);
  require_threads(threads - 1, stack, "executor (" + std::to_string(threads) + " threads)");
  impl_ = std::make_unique<Impl>(threads);
}
Executor::~Executor() = default;

void Executor::set_clock_scale(double scale) {
  if (!(scale > 0) || !std::isfinite(scale))
    throw UsageError("clock scale must be a finite number > 0, got " + std::to_string(scale));
  clock_scale_ = scale;
}

Trace Executor::run(Policy& policy, TileRenderer& renderer, std::span<const Rect> tiles, Observer* observer) {
  Trace t;
  run(policy, renderer, tiles, t, observer);
  return t;
}

void Executor::run(Policy& policy, TileRenderer& renderer, std::span<const Rect> tiles, Trace& trace,
                   Observer* observer) {
  if (observer) observer->on_frame_begin(threads_, tiles.size());
  ExecutorContext ctx(threads_, tiles, renderer, observer, clock_scale_);
  tsan::release();
  impl_->arena.execute([&] {
    tsan::acquire();
    try {
      policy.run(ctx);
    } catch (...) {
      ctx.fail(std::current_exception());
    }
    ctx.wait_spawned(0);  // nothing spawned may outlive the frame, even when run() threw
    tsan::release();
  });
  tsan::acquire();
  ctx.finish(trace, policy.name());
  trace.setup_host_s = trace.prepare_s * clock_scale_;  // the trace's clock may be slowed; the set-up was not
  trace.teardown_host_s = (trace.frame_s - trace.work_end_s) * clock_scale_;
}

}  // namespace parz::sched
