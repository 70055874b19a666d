// job-sharing (Whitman): each worker starts on a contiguous region of the tile set (as static).
// A worker that runs out of work takes the lower half of the remaining work of the most
// loaded worker without interrupting it: the later half of its unstarted tiles, or, when
// only its current tile is left, the lower half of that tile's unclaimed rows (never fewer
// than min_rows each). The owner renders in bands of band_rows and claims each band under its
// region lock, so a sharer never takes rows already being rendered.
#include <deque>
#include <memory>
#include <mutex>

#include "infos.hpp"

namespace parz::policies {
namespace {

using sched::Rect;

struct alignas(64) Region {
  std::mutex mu;             // guards everything below
  std::deque<Rect> pending;  // not yet started, in order
  Rect current;
  int next = 0, end = 0;  // unclaimed rows [next, end) of current
  bool active = false;
  std::int64_t remaining() const {
    std::int64_t r = active ? std::int64_t{end > next ? end - next : 0} * current.width() : 0;
    for (const auto& p : pending) r += p.area();
    return r;
  }
};

class JobSharingPolicy final : public sched::Policy {
 public:
  JobSharingPolicy(int band_rows, int min_rows) : band_(band_rows), min_rows_(min_rows) {}
  std::string name() const override { return "job-sharing"; }
  std::string params() const override {
    return "band_rows=" + std::to_string(band_) + ",min_rows=" + std::to_string(min_rows_);
  }

  void run(sched::FrameContext& ctx) override {
    const auto tiles = ctx.tiles();
    const auto p = static_cast<std::size_t>(ctx.threads());
    std::unique_ptr<Region[]> regions(new Region[p]);
    for (std::size_t w = 0; w < p; ++w)
      for (std::size_t i = tiles.size() * w / p; i < tiles.size() * (w + 1) / p; ++i)
        regions[w].pending.push_back(tiles[i]);
    std::mutex share_mu;  // serialises sharers; taken before a region lock, never after

    auto share = [&](int w) -> bool {
      std::lock_guard share_lock(share_mu);
      while (!ctx.cancelled()) {
        int victim = -1;
        std::int64_t most = 0;
        for (std::size_t v = 0; v < p; ++v) {
          if (static_cast<int>(v) == w) continue;
          std::lock_guard l(regions[v].mu);
          const bool can =
              !regions[v].pending.empty() || (regions[v].active && regions[v].end - regions[v].next >= 2 * min_rows_);
          if (!can) continue;
          if (const std::int64_t left = regions[v].remaining(); left > most) {
            most = left;
            victim = static_cast<int>(v);
          }
        }
        if (victim < 0) return false;
        std::vector<Rect> taken;
        {
          Region& v = regions[static_cast<std::size_t>(victim)];
          std::lock_guard l(v.mu);
          if (!v.pending.empty()) {
            const std::size_t take = (v.pending.size() + 1) / 2;
            taken.assign(v.pending.end() - static_cast<std::ptrdiff_t>(take), v.pending.end());
            v.pending.resize(v.pending.size() - take);
          } else if (v.active && v.end - v.next >= 2 * min_rows_) {
            const int mid = v.next + (v.end - v.next) / 2;
            taken.push_back(v.current.rows(mid, v.end));
            v.end = mid;
          } else {
            continue;  // it moved on since we looked; choose again
          }
        }
        {
          std::lock_guard l(regions[static_cast<std::size_t>(w)].mu);
          for (const auto& r : taken) regions[static_cast<std::size_t>(w)].pending.push_back(r);
        }
        for (const auto& r : taken) ctx.record_share(w, victim, r);
        return true;
      }
      return false;
    };

    ctx.run_workers([&](int w) {
      Region& me = regions[static_cast<std::size_t>(w)];
      while (!ctx.cancelled()) {
        Rect task;
        {
          std::unique_lock l(me.mu);
          if (me.pending.empty()) {
            l.unlock();
            if (!share(w)) return;
            continue;
          }
          task = me.pending.front();
          me.pending.pop_front();
          me.current = task;
          me.next = task.y0;
          me.end = task.y1;
          me.active = true;
        }
        ctx.run_task(w, task, [&](int y, double) {
          std::lock_guard l(me.mu);
          const int e = std::min(y + band_, me.end);
          if (e > y) me.next = e;
          return e;
        });
        std::lock_guard l(me.mu);
        me.active = false;
      }
    });
  }

 private:
  int band_, min_rows_;
};

}  // namespace

sched::PolicyInfo detail::job_sharing_info() {
  return {
      "job-sharing",
      "contiguous region per worker; an idle worker takes the lower half of the most loaded "
      "worker's remaining work without stopping it",
      {{"band_rows", sched::ParamType::integer, 4, 1, 1 << 16, "rows the owner claims per band"},
       {"min_rows", sched::ParamType::integer, 4, 1, 1 << 16, "smallest number of rows a split leaves on either side"}},
      "min_rows rows of one tile (tiles are shared whole while unstarted)",
      "no: initial regions are fixed, shares depend on timing (recorded as share events)",
      "one mutex per worker region (owner claims bands under it); sharers are serialised by a "
      "share mutex taken before any region mutex, and hold one region mutex at a time",
      "Whitman (1992, 1994), dynamic job sharing for ray tracing",
      [](const sched::ParamValues& p) {
        return std::make_unique<JobSharingPolicy>(static_cast<int>(p.integer("band_rows")),
                                                  static_cast<int>(p.integer("min_rows")));
      },
      {.bands = true, .splits = true, .stress = {"band_rows=1,min_rows=1"}}};
}

}  // namespace parz::policies
