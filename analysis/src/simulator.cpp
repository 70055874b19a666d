// The virtual-time FrameContext, its turn-passing scheduler and the stealing model.
#include "parz/analysis/simulator.hpp"
#include "parz/base/error.hpp"

#include <algorithm>
#include <chrono>
#include <deque>
#include <memory>
#include <queue>
#include <semaphore>
#include <stdexcept>
#include <thread>

#include "parz/scheduling/executor.hpp"
#include "parz/scheduling/threads.hpp"

#if defined(__linux__)
#include <sys/prctl.h>
#endif

namespace parz::analysis {
namespace {

using sched::Rect;

std::uint64_t mix64(std::uint64_t x) {  // splitmix64
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

/// Threads kept across simulations (one pool per calling thread): creating and joining 1024
/// threads per run cost more than the simulation itself at P = 1024. Each pool thread runs
/// one job at a time, handed over through its own semaphores. Every thread a frame needs is
/// started (reserve) before any job is handed out: a thread the system refuses then stops
/// the frame before it began, with nothing waiting on it.
class ThreadPool {
 public:
  ~ThreadPool() {
    for (auto& s : slots_) {
      s->stop = true;
      s->start.release();
    }
    for (auto& s : slots_) pthread_join(s->thread, nullptr);
  }
  /// Start threads until there are `n`; throws sched::ThreadLimitError naming the limits.
  void reserve(std::size_t n) {
    while (slots_.size() < n) {
      auto slot = std::make_unique<Slot>();
      Slot* raw = slot.get();
      slot->thread = sched::start_thread(
          [raw] {
            while (true) {
              raw->start.acquire();
              if (raw->stop) return;
              raw->job();
              raw->job = nullptr;
              raw->finished.release();
            }
          },
          kStackBytes, "simulate (" + std::to_string(n) + " simulated workers)", static_cast<int>(slots_.size()),
          static_cast<int>(n));
      slots_.push_back(std::move(slot));
    }
  }
  /// Run `job` on pool thread i (reserve(i + 1) first).
  void run(std::size_t i, std::function<void()> job) {
    slots_.at(i)->job = std::move(job);
    slots_[i]->start.release();
  }
  /// Wait until the jobs of threads 0..n-1 have returned (as join would).
  void wait(std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) slots_[i]->finished.acquire();
  }

 private:
  // A simulated worker runs a policy's loop and the simulation's bookkeeping, never the
  // kernel: 1 MiB of stack (the default 8 MiB made 1024 workers need 8 GiB of address
  // space); the sanitizers' instrumented frames get the default.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  static constexpr std::size_t kStackBytes = 0;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
  static constexpr std::size_t kStackBytes = 0;
#else
  static constexpr std::size_t kStackBytes = std::size_t{1} << 20;
#endif
#else
  static constexpr std::size_t kStackBytes = std::size_t{1} << 20;
#endif
  struct Slot {
    pthread_t thread{};
    std::function<void()> job;
    std::binary_semaphore start{0}, finished{0};
    bool stop = false;
  };
  std::vector<std::unique_ptr<Slot>> slots_;
};

ThreadPool& pool() {
  thread_local ThreadPool p;
  return p;
}

struct SimWorker {
  int id = 0;
  double t = 0;  // virtual time
  std::binary_semaphore go{0};
  std::deque<std::function<void(int)>> spawned;  // own newest at the back, stolen from the front
  std::function<bool()> wake_if;                 // while blocked: the condition that makes waking it worth a switch
  bool blocked = false, in_loop = true, done = false;
  bool in_wait = false;  // blocked in FrameContext::wait (a policy's), not idle in the spawn pool
};

thread_local SimWorker* t_current = nullptr;

class SimContext final : public sched::FrameContext {
 public:
  SimContext(const Profile& profile, std::span<const Rect> tiles, int threads, const SimOptions& o,
             sched::Observer* observer)
      : profile_(profile),
        tiles_(tiles),
        opt_(o),
        log_(threads, observer),
        rng_(mix64(o.seed)),
        jitter_rng_(mix64(o.seed ^ 0x6a09e667f3bcc909ull)) {
    if (!(o.jitter >= 0 && o.jitter < 1))
      throw UsageError("simulate: jitter must be in [0, 1), got " + std::to_string(o.jitter));
    overhead_ = o.task_overhead_s >= 0 ? o.task_overhead_s : profile.task_overhead_s;
    sync_ = profile.sync.costs(profile.sync.charged_threads(threads, o.synchronisation));
    for (int w = 0; w < threads; ++w) {
      workers_.push_back(std::make_unique<SimWorker>());
      workers_.back()->id = w;
    }
    created_ = std::chrono::steady_clock::now();
  }

  int threads() const override { return static_cast<int>(workers_.size()); }
  std::span<const Rect> tiles() const override { return tiles_; }
  bool cancelled() const override { return cancelled_; }
  double now() const override { return t_current ? t_current->t : end_s_; }
  const std::vector<double>& cost_estimates() override {
    if (!costs_ready_) costs_ = profile_.estimate_points(tiles_), costs_ready_ = true;
    return costs_;
  }

  void run_workers(const std::function<void(int)>& loop) override {
    if (started_) throw InternalError("FrameContext::run_workers called twice in one frame");
    started_ = true;
    setup_host_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - created_).count();
    loops_left_ = threads();
    pool().reserve(workers_.size());  // every thread up before any job: a refusal leaves none waiting
    for (auto& w : workers_) {
      // the executor's workers begin one after another (Profile::sync)
      w->t = sync_.start_offset_s(threads(), w->id);
      ready_.push({w->t, seq_++, w.get()});
      pool().run(static_cast<std::size_t>(w->id), [this, &loop, w = w.get()] { body(*w, loop); });
    }
    SimWorker* first = pick_next();
    first->go.release();
    driver_.acquire();
    pool().wait(workers_.size());
    for (auto& w : workers_) end_s_ = std::max(end_s_, w->t);
    workers_done_ = std::chrono::steady_clock::now();
    if (!error_.empty()) throw InternalError(error_);
  }

  sched::TaskResult run_task(int worker, const Rect& rect, const sched::BandRule& rule) override {
    SimWorker& me = self(worker);
    sched::TaskRecord rec = log_.begin_task(worker, rect, me.t);
    int cursor = rect.y0;
    double pending = overhead_;  // the framework's share, paid with the first band
    if (rect.empty()) cursor = rect.y1;
    while (!cancelled_ && cursor < rect.y1) {
      int end = rect.y1;
      if (rule) end = std::min(rule(cursor, me.t - rec.start_s), rect.y1);
      if (end <= cursor) break;
      rec.counters += profile_.predict_band_counters(rect, cursor, end);
      advance(me, pending + jittered(profile_.predict_band_s(rect, cursor, end)));
      pending = 0;
      cursor = end;
    }
    if (pending > 0) advance(me, pending);
    rec.rect = rect.rows(rect.y0, std::max(cursor, rect.y0));
    rec.end_s = me.t;
    log_.end_task(rec);
    return {rec.rect, cursor, false};
  }

  void wait(std::unique_lock<std::mutex>& lock, const std::function<bool()>& ready) override {
    SimWorker& me = self(-1);
    while (!(cancelled_ || ready())) {
      lock.unlock();
      me.in_wait = true;
      block(me, [&] { return cancelled_ || ready(); });
      me.in_wait = false;
      lock.lock();
    }
  }

  // Wakes the blocked workers whose condition now holds. Checking it here, on the notifier's
  // turn, is what a woken waiter would do first; it saves the turn hand-overs of a thundering
  // herd (1023 idle workers woken per task end at P = 1024). Reading the policy's state
  // without its mutex is safe: only the worker holding the turn runs.
  void notify_all() override {
    const double t = now();
    std::size_t kept = 0;
    // The executor's notify_all wakes every waiter, and each takes the policy's mutex in turn
    // to re-check: the k-th blocked worker resumes wake_delay_s(P, k) after the call
    // (Profile::sync), whether or not those before it had a reason to wake.
    // (A worker idle in the spawn pool is woken by the pool's own stealing, priced by steal_s.)
    int k = 0;
    for (SimWorker* w : blocked_) {
      const double delay = w->in_wait ? sync_.wake_delay_s(k++) : 0.0;
      if (!w->wake_if || w->wake_if()) {
        w->blocked = false;
        w->t = std::max(w->t, t + delay);
        ready_.push({w->t, seq_++, w});
      } else {
        blocked_[kept++] = w;
      }
    }
    blocked_.resize(kept);
  }

  void spawn(int worker, std::function<void(int)> task) override {
    self(worker).spawned.push_back(std::move(task));
    ++outstanding_;
    ++queued_;
    notify_all();  // idle thieves look again
  }

  void wait_spawned(int worker) override {
    help(self(worker), [this] { return outstanding_ == 0; });
  }

  sched::Trace finish(const std::string& policy) {
    const double teardown_s =  // first: what follows is the simulator's own bookkeeping
        started_ ? std::chrono::duration<double>(std::chrono::steady_clock::now() - workers_done_).count() : 0.0;
    sched::Trace trace;
    if (!started_) end_s_ = 0;
    log_.finish(trace, policy, end_s_, 0.0, end_s_);
    trace.setup_host_s = setup_host_s_;
    trace.teardown_host_s = teardown_s;
    return trace;
  }

 protected:
  sched::FrameLog& log() override { return log_; }

 private:
  struct Ready {
    double t;
    std::uint64_t seq;
    SimWorker* w;
    bool operator>(const Ready& o) const { return t > o.t || (t == o.t && seq > o.seq); }
  };

  SimWorker& self(int worker) {
    if (!t_current) throw InternalError("simulator: a FrameContext call outside the workers");
    if (worker >= 0 && worker != t_current->id)
      throw InternalError("simulator: worker " + std::to_string(t_current->id) + " called with worker id " +
                          std::to_string(worker));
    return *t_current;
  }

  void body(SimWorker& me, const std::function<void(int)>& loop) {
    me.go.acquire();
    t_current = &me;
    try {
      loop(me.id);
    } catch (const std::exception& e) {
      fail(std::string("simulator: worker loop threw: ") + e.what());
    }
    me.in_loop = false;
    if (--loops_left_ == 0) notify_all();  // thieves waiting for the last loop may finish
    // like an arena thread: steal spawned work until the frame has none left
    help(me, [this] { return outstanding_ == 0 && loops_left_ == 0; });
    me.done = true;
    SimWorker* next = pick_next();
    t_current = nullptr;
    if (next) next->go.release();
    else driver_.release();
  }

  /// Run own tasks (newest first), else steal (oldest of a random victim that has some),
  /// else block, until `finished()` or the frame is cancelled.
  template <class F>
  void help(SimWorker& me, F finished) {
    while (!cancelled_ && !finished()) {
      std::function<void(int)> task;
      if (!me.spawned.empty()) {
        task = std::move(me.spawned.back());
        me.spawned.pop_back();
        --queued_;
      } else {
        if (queued_ == 0) {  // nothing anywhere to steal: sleep until a spawn or the end
          block(me, [&] { return cancelled_ || queued_ > 0 || finished(); });
          continue;
        }
        std::vector<SimWorker*> victims;
        for (auto& w : workers_)
          if (w.get() != &me && !w->spawned.empty()) victims.push_back(w.get());
        rng_ = mix64(rng_);
        SimWorker* v = victims[rng_ % victims.size()];
        task = std::move(v->spawned.front());
        v->spawned.pop_front();
        --queued_;
        advance(me, opt_.steal_s);
      }
      try {
        task(me.id);
      } catch (const std::exception& e) {
        fail(std::string("simulator: a spawned task threw: ") + e.what());
      }
      if (--outstanding_ == 0) notify_all();
    }
  }

  double jittered(double s) {
    if (opt_.jitter == 0) return s;
    jitter_rng_ = mix64(jitter_rng_);
    const double u = static_cast<double>(jitter_rng_ >> 11) * 0x1.0p-53;  // [0, 1)
    return s * (1 + opt_.jitter * (2 * u - 1));
  }

  /// Charge `dt` virtual seconds to `me` and let earlier workers run first.
  void advance(SimWorker& me, double dt) {
    me.t += dt;
    ready_.push({me.t, seq_++, &me});
    switch_from(me);
  }

  void block(SimWorker& me, std::function<bool()> wake_if) {
    me.blocked = true;
    me.wake_if = std::move(wake_if);
    blocked_.push_back(&me);
    switch_from(me);
    me.wake_if = nullptr;
  }

  void switch_from(SimWorker& me) {
    SimWorker* next = pick_next();
    if (next == &me) return;
    if (!next) throw InternalError("simulator: no runnable worker");  // pick_next never leaves none
    next->go.release();
    me.go.acquire();
    t_current = &me;
  }

  /// The earliest ready worker; when none is ready but some are blocked, the policy has
  /// deadlocked: record it, cancel the frame and let the blocked workers return.
  SimWorker* pick_next() {
    if (ready_.empty() && !blocked_.empty()) {
      bool all_idle_thieves = true;
      for (SimWorker* w : blocked_) all_idle_thieves = all_idle_thieves && !w->in_loop;
      if (!(all_idle_thieves && outstanding_ == 0 && loops_left_ == 0))
        fail(
            "simulator: the policy deadlocked: every worker is blocked in FrameContext::wait with no runnable "
            "worker left");
      for (SimWorker* w : blocked_) w->wake_if = nullptr;  // cancelled or finished: everyone wakes
      notify_all();
    }
    while (!ready_.empty()) {
      SimWorker* w = ready_.top().w;
      ready_.pop();
      // a woken waiter whose condition no longer holds (another took the work first) would
      // only check it and block again: do that here, without handing it the turn
      if (w->wake_if && !cancelled_ && !w->wake_if()) {
        w->blocked = true;
        blocked_.push_back(w);
        continue;
      }
      return w;
    }
    if (!blocked_.empty()) return pick_next();  // all re-blocked: the checks above decide
    return nullptr;
  }

  void fail(const std::string& what) {
    if (error_.empty()) error_ = what;
    cancelled_ = true;
  }

  const Profile& profile_;
  std::span<const Rect> tiles_;
  SimOptions opt_;
  sched::FrameLog log_;
  double overhead_ = 0;
  SyncCosts sync_;  // the synchronisation charged (Profile::sync at the charged worker count)
  std::vector<std::unique_ptr<SimWorker>> workers_;
  // touched only by the worker holding the turn (the semaphores order every hand-over)
  std::priority_queue<Ready, std::vector<Ready>, std::greater<>> ready_;
  std::vector<SimWorker*> blocked_;
  std::uint64_t seq_ = 0, rng_, jitter_rng_;
  std::int64_t outstanding_ = 0;  // spawned and not finished
  std::int64_t queued_ = 0;       // spawned and not yet taken from a deque
  int loops_left_ = 0;
  bool cancelled_ = false, started_ = false, costs_ready_ = false;
  std::vector<double> costs_;
  std::string error_;
  double end_s_ = 0;
  std::chrono::steady_clock::time_point created_;       // the end of construction, just before Policy::run
  double setup_host_s_ = 0;                             // host time from created_ to run_workers
  std::chrono::steady_clock::time_point workers_done_;  // run_workers returned (finish() follows Policy::run)
  std::binary_semaphore driver_{0};
};

}  // namespace

sched::Trace simulate(sched::Policy& policy, const Profile& profile, std::span<const Rect> tiles, int threads,
                      const SimOptions& options, sched::Observer* observer) {
  if (threads < 1 || threads > sched::Executor::kMaxThreads)
    throw UsageError("simulate: threads must be in 1.." + std::to_string(sched::Executor::kMaxThreads) + ", got " +
                     std::to_string(threads));
  if (observer) observer->on_frame_begin(threads, tiles.size());
  SimContext ctx(profile, tiles, threads, options, observer);
  policy.run(ctx);
  return ctx.finish(policy.name());
}

namespace {
/// Linux lets a sleeping thread wake up to 50 us late by default (timer slack): ask for 1 ns
/// on every thread that sleeps for us, once.
void tight_timer_slack() {
#if defined(__linux__)
  thread_local const bool slack_set = ::prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) == 0;
  (void)slack_set;
#endif
}
std::chrono::steady_clock::duration model_time(double s) {
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}
}  // namespace

void EmulatedRenderer::sleep_for_model(double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + model_time(seconds);
  if (!cancel_) {
    std::this_thread::sleep_until(deadline);
    return;
  }
  // in slices, so that a cancel is seen within 50 ms (to the same absolute deadline)
  while (true) {
    if (cancel_->load(std::memory_order_relaxed)) throw Cancelled();
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) return;
    std::this_thread::sleep_until(std::min(deadline, now + std::chrono::milliseconds(50)));
  }
}

sched::Counters EmulatedRenderer::render(const Rect& rect) {
  tight_timer_slack();
  sleep_for_model(scale_ * profile_.predict_s(rect));
  return profile_.predict_counters(rect);
}

sched::Counters EmulatedRenderer::render_bands(const Rect& rect, sched::BandSource& bands) {
  tight_timer_slack();
  sched::Counters k;
  while (const auto band = bands.next_band()) {  // what the framework spends between bands is not slept off
    sleep_for_model(scale_ * profile_.predict_band_s(rect, band->y0, band->y1));
    k += profile_.predict_band_counters(rect, band->y0, band->y1);
  }
  return k;
}

std::vector<double> EmulatedRenderer::estimate_costs(std::span<const Rect> rects) {
  return profile_.estimate_points(rects);
}

namespace {
/// The emulation's warm-up frame: every worker of the arena started and asleep at once, nothing
/// rendered. Not the measured policy: a policy that learns from frames (previous-frame) would
/// otherwise enter the measured frame knowing its exact costs, which a simulated single frame
/// does not (it made fuel's emulated previous-frame 8-34% faster than its simulation).
class ArenaWarmUp final : public sched::Policy {
 public:
  std::string name() const override { return "warm-up"; }
  void run(sched::FrameContext& ctx) override {
    ctx.run_workers([](int) { std::this_thread::sleep_for(std::chrono::milliseconds(1)); });
  }
};
}  // namespace

sched::Trace emulate(sched::Policy& policy, const Profile& profile, std::span<const Rect> tiles, int threads,
                     double scale, const std::atomic<bool>* cancel) {
  if (threads < 1 || threads > kMaxEmulatedThreads)
    throw UsageError("emulation runs real threads: 1.." + std::to_string(kMaxEmulatedThreads) + ", got " +
                     std::to_string(threads));
  EmulatedRenderer renderer(profile, scale, cancel);
  sched::Executor ex(threads);
  ex.set_clock_scale(scale);
  ArenaWarmUp warm_up;
  ex.run(warm_up, renderer, tiles);
  return ex.run(policy, renderer, tiles);  // setup_host_s in host seconds: the executor undoes its scale
}

}  // namespace parz::analysis
