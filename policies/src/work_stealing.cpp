// work-stealing: the tile set is bisected recursively into the framework's spawn pool
// (FrameContext::spawn: a tbb::task_group on real threads, a documented model of TBB's
// stealing under simulation); each worker works depth-first on its own halves and idle
// workers steal the oldest (largest) pending halves. A half run by another worker than the
// one that spawned it is recorded as a steal.
#include <algorithm>
#include <functional>

#include "infos.hpp"

namespace parz::policies {
namespace {

class WorkStealingPolicy final : public sched::Policy {
 public:
  explicit WorkStealingPolicy(std::size_t grain) : grain_(grain) {}
  std::string name() const override { return "work-stealing"; }
  std::string params() const override { return "grain=" + std::to_string(grain_); }
  void run(sched::FrameContext& ctx) override {
    const auto tiles = ctx.tiles();
    auto bounds = [&](std::size_t lo, std::size_t hi) {
      sched::Rect b = tiles[lo];
      for (std::size_t i = lo + 1; i < hi; ++i)
        b = {std::min(b.x0, tiles[i].x0), std::min(b.y0, tiles[i].y0), std::max(b.x1, tiles[i].x1),
             std::max(b.y1, tiles[i].y1)};
      return b;
    };
    // run_workers gives each worker the same entry; worker 0 seeds the task tree, the others
    // return at once and steal from the spawn pool until the frame's spawned tasks are done.
    std::function<void(std::size_t, std::size_t, int, int)> range = [&](std::size_t lo, std::size_t hi, int spawner,
                                                                        int me) {
      if (spawner >= 0 && me != spawner) ctx.record_steal(me, spawner, bounds(lo, hi));
      while (hi - lo > grain_) {
        const std::size_t mid = lo + (hi - lo) / 2;
        ctx.spawn(me, [&range, mid, hi, me](int runner) { range(mid, hi, me, runner); });
        hi = mid;
      }
      for (std::size_t i = lo; i < hi && !ctx.cancelled(); ++i) ctx.run_task(me, tiles[i]);
    };
    ctx.run_workers([&](int w) {
      if (w == 0 && !tiles.empty()) range(0, tiles.size(), -1, 0);
      if (w == 0) ctx.wait_spawned(0);
    });
  }

 private:
  std::size_t grain_;
};

}  // namespace

sched::PolicyInfo detail::work_stealing_info() {
  return {"work-stealing",
          "recursive bisection of the tile set into the spawn pool (a tbb::task_group); idle threads steal halves",
          {{"grain", sched::ParamType::integer, 1, 1, 1 << 20, "tiles per leaf task"}},
          "grain tiles; never splits a tile",
          "no: who runs what depends on steals (recorded as steal events)",
          "TBB's work-stealing deques (FrameContext::spawn); no lock of ours",
          "Nieh & Levoy (1992) style task stealing, via oneTBB",
          [](const sched::ParamValues& p) {
            return std::make_unique<WorkStealingPolicy>(static_cast<std::size_t>(p.integer("grain")));
          },
          {.spawns = true, .stress = {"grain=3"}}};
}

}  // namespace parz::policies
