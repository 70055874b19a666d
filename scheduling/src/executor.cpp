// Executor and FrameContext. Each worker logs its own tasks and decisions into its own
// buffer (no lock on the hot path); the failure record is the only shared mutable state and
// has its own mutex. The arena is created once per executor and reused frame after frame.
#include "parz/scheduling/executor.hpp"

#include <tbb/global_control.h>
#include <tbb/task_arena.h>
#include <tbb/task_group.h>

#include "parz/scheduling/tsan.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <stdexcept>

namespace parz::sched {

std::string_view to_string(EventKind k) {
  switch (k) {
    case EventKind::split: return "split";
    case EventKind::steal: return "steal";
    case EventKind::share: return "share";
  }
  return "?";
}

struct alignas(64) WorkerLog {
  std::vector<TaskRecord> tasks;
  std::vector<Event> events;
  std::uint64_t next_id = 0;
};

struct FrameState {
  int threads = 1;
  std::span<const Rect> tiles;
  TileRenderer* renderer = nullptr;
  Observer* observer = nullptr;
  Clock::time_point t0;
  std::vector<WorkerLog> logs;

  std::atomic<bool> cancelled{false};
  std::mutex fail_mu;  // guards failure, failure_s, failure_what, wakers
  std::exception_ptr failure;
  double failure_s = 0;
  std::string failure_what;
  std::vector<std::function<void()>> wakers;

  bool costs_ready = false;  // touched only by the thread in Policy::run, before run_workers
  std::vector<double> costs;
  bool workers_started = false;
  double work_begin_s = -1, work_end_s = -1;

  double now() const { return std::chrono::duration<double>(Clock::now() - t0).count(); }

  void fail(std::exception_ptr e) {
    std::vector<std::function<void()>> wake;
    {
      std::lock_guard lock(fail_mu);
      if (failure) return;
      failure = e;
      try {
        std::rethrow_exception(e);
      } catch (const std::exception& ex) {
        failure_what = ex.what();
      } catch (...) {
        failure_what = "unknown exception";
      }
      cancelled.store(true, std::memory_order_seq_cst);
      failure_s = now();  // after the flag: a task whose start is later than this never renders
      wake = wakers;
    }
    for (auto& w : wake) w();
  }
};

int FrameContext::threads() const { return s_.threads; }
std::span<const Rect> FrameContext::tiles() const { return s_.tiles; }
bool FrameContext::cancelled() const { return s_.cancelled.load(std::memory_order_seq_cst); }
double FrameContext::now() const { return s_.now(); }

const std::vector<double>& FrameContext::cost_estimates() {
  if (!s_.costs_ready) {
    s_.costs = s_.renderer->estimate_costs(s_.tiles);
    if (!s_.costs.empty() && s_.costs.size() != s_.tiles.size())
      throw std::logic_error("TileRenderer::estimate_costs returned " + std::to_string(s_.costs.size()) +
                             " estimates for " + std::to_string(s_.tiles.size()) + " rects");
    s_.costs_ready = true;
  }
  return s_.costs;
}

void FrameContext::on_cancel(std::function<void()> wake) {
  bool now_cancelled = false;
  {
    std::lock_guard lock(s_.fail_mu);
    s_.wakers.push_back(wake);
    now_cancelled = static_cast<bool>(s_.failure);
  }
  if (now_cancelled) wake();
}

int FrameContext::current_worker() {
  const int i = tbb::this_task_arena::current_thread_index();
  return i < 0 ? 0 : i;
}

void FrameContext::run_workers(const std::function<void(int)>& loop) {
  if (s_.workers_started) throw std::logic_error("FrameContext::run_workers called twice in one frame");
  s_.workers_started = true;
  s_.work_begin_s = s_.now();
  auto guarded = [&](int w) {
    try {
      loop(w);
    } catch (...) {
      s_.fail(std::current_exception());
    }
  };
  tbb::task_group tg;
  for (int w = 1; w < s_.threads; ++w) {
    tsan::release();
    tg.run(tsan::Handoff([&guarded, w] { guarded(w); }));
  }
  guarded(0);
  tg.wait();
  tsan::acquire();
  s_.work_end_s = s_.now();
}

namespace {

class TaskBands final : public BandSource {
 public:
  TaskBands(FrameState& s, const Rect& rect, const BandRule& rule, double start_s)
      : s_(s), rect_(rect), rule_(rule), start_s_(start_s), cursor_(rect.y0), finished_(rect.y0) {}
  std::optional<Rect> next_band() override {
    finished_ = cursor_;  // the renderer asks for the next band only after finishing the last
    if (s_.cancelled.load(std::memory_order_seq_cst) || cursor_ >= rect_.y1) return std::nullopt;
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
  FrameState& s_;
  const Rect& rect_;
  const BandRule& rule_;
  double start_s_;
  int cursor_, finished_;
};

}  // namespace

TaskResult FrameContext::run_task(int worker, const Rect& rect, const BandRule& rule) {
  if (worker < 0 || worker >= s_.threads)
    throw std::logic_error("run_task: worker " + std::to_string(worker) + " outside 0.." +
                           std::to_string(s_.threads - 1));
  WorkerLog& log = s_.logs[static_cast<std::size_t>(worker)];
  TaskRecord rec;
  rec.worker = worker;
  rec.assigned = rect;
  rec.id = (static_cast<std::uint64_t>(worker) << 40) | log.next_id++;
  rec.start_s = s_.now();
  if (s_.observer) s_.observer->on_task_start(worker, rec.id, rect, rec.start_s);
  TaskBands bands(s_, rect, rule, rec.start_s);
  bool failed = false;
  int done_to = rect.y0;
  if (!rect.empty()) {
    try {
      rec.counters = s_.renderer->render_bands(rect, bands);
      done_to = bands.cursor();
    } catch (...) {
      failed = true;
      done_to = bands.finished();
      s_.fail(std::current_exception());
    }
  } else {
    done_to = rect.y1;
  }
  rec.rect = rect.rows(rect.y0, std::max(done_to, rect.y0));
  rec.end_s = s_.now();
  rec.ok = !failed;
  log.tasks.push_back(rec);
  if (s_.observer) s_.observer->on_task_end(rec);
  return {rec.rect, done_to, failed};
}

void FrameContext::record_split(int worker, const Rect& remainder) {
  Event e{EventKind::split, worker, -1, remainder, s_.now()};
  s_.logs[static_cast<std::size_t>(worker)].events.push_back(e);
  if (s_.observer) s_.observer->on_event(e);
}
void FrameContext::record_steal(int thief, int victim, const Rect& rect) {
  Event e{EventKind::steal, thief, victim, rect, s_.now()};
  s_.logs[static_cast<std::size_t>(thief)].events.push_back(e);
  if (s_.observer) s_.observer->on_event(e);
}
void FrameContext::record_share(int taker, int giver, const Rect& rect) {
  Event e{EventKind::share, taker, giver, rect, s_.now()};
  s_.logs[static_cast<std::size_t>(taker)].events.push_back(e);
  if (s_.observer) s_.observer->on_event(e);
}

struct Executor::Impl {
  explicit Impl(int n)
      : control(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(n)), arena(n) {}
  tbb::global_control control;  // first: lets the arena have n threads even beyond the cores
  tbb::task_arena arena;
};

Executor::Executor(int threads) : threads_(threads) {
  if (threads < 1 || threads > kMaxThreads)
    throw std::invalid_argument("threads must be in 1.." + std::to_string(kMaxThreads) + ", got " +
                                std::to_string(threads));
  impl_ = std::make_unique<Impl>(threads);
}
Executor::~Executor() = default;

Trace Executor::run(Policy& policy, TileRenderer& renderer, std::span<const Rect> tiles, Observer* observer) {
  Trace t;
  run(policy, renderer, tiles, t, observer);
  return t;
}

void Executor::run(Policy& policy, TileRenderer& renderer, std::span<const Rect> tiles, Trace& trace,
                   Observer* observer) {
  FrameState s;
  s.threads = threads_;
  s.tiles = tiles;
  s.renderer = &renderer;
  s.observer = observer;
  s.logs.resize(static_cast<std::size_t>(threads_));
  s.t0 = Clock::now();
  if (observer) observer->on_frame_begin(threads_, tiles.size());

  FrameContext ctx(s);
  tsan::release();
  impl_->arena.execute([&] {
    tsan::acquire();
    try {
      policy.run(ctx);
    } catch (...) {
      {
        std::lock_guard lock(s.fail_mu);
        s.wakers.clear();  // they belong to the policy's frame, which has unwound
      }
      s.fail(std::current_exception());
    }
    tsan::release();
  });
  tsan::acquire();
  const double end = s.now();
  if (s.work_begin_s < 0) s.work_begin_s = s.work_end_s = end;  // policy ran no workers (no tiles)

  trace = Trace{};
  trace.policy = policy.name();
  trace.threads = threads_;
  trace.frame_s = end;
  trace.prepare_s = s.work_begin_s;
  trace.work_begin_s = s.work_begin_s;
  trace.work_end_s = s.work_end_s;
  for (int w = 0; w < threads_; ++w) {
    auto& log = s.logs[static_cast<std::size_t>(w)];
    double t = s.work_begin_s;
    for (const auto& task : log.tasks) {
      if (task.start_s > t) trace.idle.push_back({w, t, task.start_s});
      t = std::max(t, task.end_s);
    }
    if (s.work_end_s > t) trace.idle.push_back({w, t, s.work_end_s});
    trace.tasks.insert(trace.tasks.end(), log.tasks.begin(), log.tasks.end());
    trace.events.insert(trace.events.end(), log.events.begin(), log.events.end());
  }
  std::stable_sort(trace.events.begin(), trace.events.end(),
                   [](const Event& a, const Event& b) { return a.t_s < b.t_s; });
  if (s.failure) {
    trace.failed = true;
    trace.failure_s = s.failure_s;
    trace.failure = s.failure_what;
  }
  if (observer) {
    for (const auto& span : trace.idle) observer->on_idle(span);
    observer->on_frame_end(trace);
  }
  if (s.failure) std::rethrow_exception(s.failure);
}

}  // namespace parz::sched
