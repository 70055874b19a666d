// Measuring the executor's start and wake-up costs, and their JSON form.
#include "parz/analysis/sync_model.hpp"
#include "parz/base/error.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>

#if defined(__linux__)
#include <sched.h>
#endif

#include "parz/analysis/cost_model.hpp"
#include "parz/scheduling/executor.hpp"

namespace parz::analysis {
namespace {

class NullRenderer final : public sched::TileRenderer {
 public:
  sched::Counters render(const sched::Rect&) override { return {}; }
};

/// Workers 1.. wait on a flag that worker 0 raises 2 ms after all are waiting, and note when
/// they resume. Worker 0 polls the count of
/// waiters rather than being notified by each: P notifications that each woke every waiter
/// so far (P^2 / 2 wake-ups, 2000 at P = 64 on 2 cores) delayed the later workers' start and
/// read the start curve's end at 3-11 ms at P = 64.
/// Every worker notes when its loop begins, then sleeps 5 ms as a renderer would: the start
/// curve of a frame whose workers go straight to work. (Started workers that blocked in a
/// wait instead read the curve's end 1.5-2x later at P = 64.)
class StartProbe final : public sched::Policy {
 public:
  std::vector<double> begin_s;
  std::string name() const override { return "start-probe"; }
  void run(sched::FrameContext& ctx) override {
    begin_s.assign(ctx.threads(), 0.0);
    ctx.run_workers([&](int w) {
      begin_s[w] = ctx.now();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    });
  }
};

class SyncProbe final : public sched::Policy {
 public:
  std::vector<double> begin_s, resumed_s;
  double notified_s = 0;
  std::string name() const override { return "sync-probe"; }
  void run(sched::FrameContext& ctx) override {
    const int n = ctx.threads();
    begin_s.assign(n, 0.0);
    resumed_s.assign(n, -1.0);
    raised_ = false;
    ctx.run_workers([&](int w) {
      begin_s[w] = ctx.now();
      if (w == 0) {
        // every other worker in its wait first (each counts itself), then 2 ms more
        while (waiting_.load() < n - 1) std::this_thread::sleep_for(std::chrono::microseconds(200));
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        {
          std::lock_guard lock(mutex_);
          raised_ = true;
          notified_s = ctx.now();
        }
        ctx.notify_all();
      } else {
        std::unique_lock lock(mutex_);
        ++waiting_;
        ctx.wait(lock, [&] { return raised_; });
        resumed_s[w] = ctx.now();
      }
    });
    waiting_ = 0;
  }

 private:
  std::mutex mutex_;
  std::atomic<int> waiting_{0};
  bool raised_ = false;
};

/// v sorted, less its first, read at fractions 0, 1/8, .., 1 of its length.
std::vector<double> curve_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  std::vector<double> out;
  for (int i = 0; i < SyncCosts::kStartPoints; ++i) {
    const double x = double(i) / (SyncCosts::kStartPoints - 1) * double(v.size() - 1);
    const std::size_t lo = static_cast<std::size_t>(x), hi = std::min(lo + 1, v.size() - 1);
    out.push_back((1 - (x - double(lo))) * v[lo] + (x - double(lo)) * v[hi] - v[0]);
  }
  return out;
}

/// The slope through the origin of v[k] against k (least squares), v sorted first.
double step_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  double num = 0, den = 0;
  for (std::size_t k = 0; k < v.size(); ++k) num += double(k) * (v[k] - v[0]), den += double(k) * double(k);
  return den > 0 ? std::max(0.0, num / den) : 0.0;
}

}  // namespace

SyncCosts SyncModel::costs(int threads) const {
  if (at.empty() || threads <= 1) return {threads, {}, 0, 0};
  auto held = [&](const SyncCosts& c) { return SyncCosts{threads, c.start_s, c.wake_s, c.wake_step_s}; };
  if (threads <= at.front().threads) return held(at.front());
  if (threads >= at.back().threads) return held(at.back());
  std::size_t hi = 1;
  while (at[hi].threads < threads) ++hi;
  const auto& a = at[hi - 1];
  const auto& b = at[hi];
  const double f = std::log2(double(threads) / a.threads) / std::log2(double(b.threads) / a.threads);
  auto mix = [&](double x, double y) { return (1 - f) * x + f * y; };
  SyncCosts c{threads, {}, mix(a.wake_s, b.wake_s), mix(a.wake_step_s, b.wake_step_s)};
  for (std::size_t i = 0; i < a.start_s.size() && i < b.start_s.size(); ++i)
    c.start_s.push_back(mix(a.start_s[i], b.start_s[i]));
  return c;
}

const char* sync_charge_name(SyncCharge c) {
  return c == SyncCharge::machine ? "machine" : c == SyncCharge::oversubscribed ? "oversubscribed" : "off";
}

SyncCharge parse_sync_charge(const std::string& text) {
  for (const auto c : {SyncCharge::machine, SyncCharge::oversubscribed, SyncCharge::off})
    if (text == sync_charge_name(c)) return c;
  throw UsageError("synchronisation: unknown charge '" + text + "' (valid: machine, oversubscribed, off)");
}

double SyncCosts::start_offset_s(int p, int k) const {
  if (k <= 0 || p <= 1 || start_s.size() < 2) return 0.0;
  const double x = std::min(1.0, double(k) / (p - 1)) * double(start_s.size() - 1);
  const std::size_t lo = std::min(static_cast<std::size_t>(x), start_s.size() - 2);
  const double f = x - double(lo);
  return (1 - f) * start_s[lo] + f * start_s[lo + 1];
}

const SyncModel& machine_sync() {
  static const SyncModel m = measure_sync();
  return m;
}

SyncModel measure_sync(const std::vector<int>& threads, int repeat) {
  SyncModel m;
#if defined(__linux__)
  cpu_set_t set;
  m.cores = sched_getaffinity(0, sizeof set, &set) == 0 ? CPU_COUNT(&set) : 0;
#endif
  if (m.cores <= 0) m.cores = static_cast<int>(std::thread::hardware_concurrency());
  NullRenderer renderer;
  const std::vector<sched::Rect> none = {sched::Rect{0, 0, 1, 1}};  // never rendered
  for (const int p : threads) {
    if (p < 2 || p > sched::Executor::kMaxThreads || (!m.at.empty() && p <= m.at.back().threads))
      throw UsageError("measure_sync: worker counts must be increasing, in 2..1024");
    sched::Executor ex(p);
    SyncProbe probe;
    StartProbe start;
    (void)ex.run(probe, renderer, none);  // the pool's threads started once, as after a first frame
    std::vector<std::vector<double>> starts(SyncCosts::kStartPoints);
    std::vector<double> wakes, steps;
    for (int r = 0; r < std::max(repeat, 1); ++r) {
      (void)ex.run(start, renderer, none);
      const auto curve = curve_of(start.begin_s);
      const auto trace = ex.run(probe, renderer, none);
      for (int i = 0; i < SyncCosts::kStartPoints; ++i) starts[i].push_back(curve[i]);
      std::vector<double> d;
      for (int w = 1; w < p; ++w) d.push_back(probe.resumed_s[w] - probe.notified_s);
      std::sort(d.begin(), d.end());
      wakes.push_back(std::max(0.0, d.front()));
      steps.push_back(step_of(d));
      (void)trace;
    }
    SyncCosts c{p, {}, quantile(wakes, 0.5), quantile(steps, 0.5)};
    for (auto& s : starts) c.start_s.push_back(std::max(c.start_s.empty() ? 0.0 : c.start_s.back(), quantile(s, 0.5)));
    m.at.push_back(std::move(c));
  }
  return m;
}

nlohmann::json SyncModel::to_json() const {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& c : at)
    a.push_back({{"threads", c.threads}, {"start_s", c.start_s}, {"wake_s", c.wake_s}, {"wake_step_s", c.wake_step_s}});
  return {{"at", a}, {"cores", cores}};
}

SyncModel SyncModel::from_json(const nlohmann::json& j) {
  SyncModel m;
  if (!j.is_object() || !j.contains("at") || !j["at"].is_array())
    throw InputError("profile: 'synchronisation.at' must be an array");
  const auto& a = j["at"];
  if (j.contains("cores")) {
    if (!j["cores"].is_number_integer() || j["cores"].get<long long>() < 0 || j["cores"].get<long long>() > 1 << 20)
      throw InputError("profile: 'synchronisation.cores' must be an integer in 0..2^20");
    m.cores = j["cores"].get<int>();
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string where = "synchronisation.at[" + std::to_string(i) + "].";
    auto num = [&](const char* key, double lo, double hi) {
      if (!a[i].is_object() || !a[i].contains(key) || !a[i][key].is_number())
        throw InputError("profile: '" + where + key + "' must be a number");
      const double v = a[i][key].get<double>();
      if (!(v >= lo && v <= hi))
        throw InputError("profile: '" + where + key + "' must be in " + std::to_string(lo) + ".." + std::to_string(hi));
      return v;
    };
    const double p = num("threads", 2, sched::Executor::kMaxThreads);
    if (p != std::floor(p) || (!m.at.empty() && p <= m.at.back().threads))
      throw InputError("profile: '" + where + "threads' must be an integer, increasing");
    SyncCosts c{static_cast<int>(p), {}, num("wake_s", 0, 1), num("wake_step_s", 0, 1)};
    const auto& s = a[i].contains("start_s") ? a[i]["start_s"] : nlohmann::json();
    if (!s.is_array() || s.size() != static_cast<std::size_t>(SyncCosts::kStartPoints))
      throw InputError("profile: '" + where + "start_s' must be an array of " +
                       std::to_string(SyncCosts::kStartPoints) + " numbers");
    for (std::size_t k = 0; k < s.size(); ++k) {
      if (!s[k].is_number() || !(s[k].get<double>() >= (c.start_s.empty() ? 0.0 : c.start_s.back())) ||
          !(s[k].get<double>() <= 1))
        throw InputError("profile: '" + where + "start_s[" + std::to_string(k) +
                         "]' must be a number in 0..1 s, not below the one before");
      c.start_s.push_back(s[k].get<double>());
    }
    m.at.push_back(std::move(c));
  }
  return m;
}

}  // namespace parz::analysis
