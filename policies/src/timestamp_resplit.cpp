// timestamp-resplit (Corrie & Mackerras): one shared queue of tasks, initially the tiles. A
// task that is still running when its time stamp (quantum_ms after it started) has passed
// stops at the next band boundary; the unrendered rows are split into `ways` pieces of at
// least min_rows each and put back at the front of the queue. ways = 2 is Corrie &
// Mackerras's halving. ways = 0 (the default) adapts: a task past its stamp stops only while
// some worker is idle, and its rest is cut into one piece per idle worker plus one, so a hot
// tile spreads over all idle workers in one step and nothing is cut while all are busy.
// Idle workers wait while split-able work is still running, so requeued pieces find takers.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <atomic>
#include <deque>
#include <mutex>

#include "infos.hpp"

namespace parz::policies {
namespace {

using sched::Rect;

std::string compact(double v) {  // "2", "0.5": the shortest form that reads back the same
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  for (int prec = 1; prec <= 17; ++prec) {
    std::snprintf(buf, sizeof buf, "%.*g", prec, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

class TimestampResplitPolicy final : public sched::Policy {
 public:
  TimestampResplitPolicy(double quantum_ms, int min_rows, int band_rows, int ways)
      : quantum_s_(quantum_ms / 1000.0), min_rows_(min_rows), band_(band_rows), ways_(ways) {}
  std::string name() const override { return "timestamp-resplit"; }
  std::string params() const override {
    return "band_rows=" + std::to_string(band_) + ",min_rows=" + std::to_string(min_rows_) +
           ",quantum_ms=" + compact(quantum_s_ * 1000.0) + ",ways=" + std::to_string(ways_);
  }

  void run(sched::FrameContext& ctx) override {
    std::mutex mu;  // guards queue, in_flight and waiting; waits go through ctx.wait
    std::deque<Rect> queue(ctx.tiles().begin(), ctx.tiles().end());
    int in_flight = 0;
    int waiting = 0;           // workers blocked in ctx.wait: notify only when someone listens
    std::atomic<int> idle{0};  // = waiting, readable without the lock by the band rule
    ctx.run_workers([&](int w) {
      while (true) {
        Rect r;
        {
          std::unique_lock l(mu);
          ++waiting;
          idle.store(waiting, std::memory_order_relaxed);
          ctx.wait(l, [&] { return !queue.empty() || in_flight == 0; });
          --waiting;
          idle.store(waiting, std::memory_order_relaxed);
          if (ctx.cancelled() || queue.empty()) return;
          r = queue.front();
          queue.pop_front();
          ++in_flight;
        }
        const auto res = ctx.run_task(w, r, [&](int y, double elapsed) {
          const bool someone_idle = ways_ != 0 || idle.load(std::memory_order_relaxed) > 0;
          if (y > r.y0 && elapsed > quantum_s_ && r.y1 - y >= 2 * min_rows_ && someone_idle) return y;  // stamp passed
          return y + band_;
        });
        bool wake = false;
        {
          std::lock_guard l(mu);
          if (!res.failed && !ctx.cancelled() && res.stopped_at < r.y1) {
            const int rows = r.y1 - res.stopped_at;
            int pieces = ways_ > 0 ? ways_ : std::max(2, waiting + 1);
            pieces = std::max(1, std::min(pieces, rows / min_rows_));
            // pushed bottom piece first, so the queue front is the top piece, in row order
            for (int p = pieces - 1; p >= 0; --p) {
              const Rect piece = r.rows(res.stopped_at + rows * p / pieces, res.stopped_at + rows * (p + 1) / pieces);
              queue.push_front(piece);
              ctx.record_split(w, piece);
            }
          }
          --in_flight;
          wake = waiting > 0 && (!queue.empty() || in_flight == 0);
        }
        if (wake) ctx.notify_all();
      }
    });
  }

 private:
  double quantum_s_;
  int min_rows_, band_, ways_;
};

}  // namespace

sched::PolicyInfo detail::timestamp_resplit_info() {
  return {
      "timestamp-resplit",
      "shared queue; a task past its time stamp stops at a band boundary and its remainder is "
      "split (in `ways` pieces, or one per idle worker plus one) and requeued",
      {{"quantum_ms", sched::ParamType::real, 2, 0.001, 1e6, "time stamp: a task may run this long before it is split"},
       {"min_rows", sched::ParamType::integer, 4, 1, 1 << 16, "smallest half a split may leave"},
       {"band_rows", sched::ParamType::integer, 4, 1, 1 << 16, "rows rendered between time-stamp checks"},
       {"ways", sched::ParamType::integer, 0, 0, 1024,
        "pieces per split: 2 = halves (Corrie & Mackerras), 0 = split only while workers are idle, one piece per idle "
        "worker plus one; 1 = requeue the rest whole"}},
      "min_rows rows of one tile",
      "no: splits depend on timing (recorded as split events)",
      "one mutex around the queue and the in-flight count, never held while rendering; idle workers block in "
      "FrameContext::wait",
      "Corrie & Mackerras (1993), parallel volume rendering on the Fujitsu AP1000",
      [](const sched::ParamValues& p) {
        return std::make_unique<TimestampResplitPolicy>(p.real("quantum_ms"), static_cast<int>(p.integer("min_rows")),
                                                        static_cast<int>(p.integer("band_rows")),
                                                        static_cast<int>(p.integer("ways")));
      },
      {.bands = true,
       .splits = true,
       .stress = {"quantum_ms=0.001,min_rows=1,band_rows=1", "quantum_ms=0.001,min_rows=1,band_rows=1,ways=2"}}};
}

}  // namespace parz::policies
