// priority-points: tiles ordered by the renderer's cost estimate (points that project into
// them), largest first, then taken dynamically: longest-processing-time-first list scheduling.
// Without estimates the tile area stands in for the cost.
#include <algorithm>
#include <atomic>
#include <numeric>

#include "infos.hpp"

namespace parz::policies {
namespace {

class PriorityPointsPolicy final : public sched::Policy {
 public:
  std::string name() const override { return "priority-points"; }
  void run(sched::FrameContext& ctx) override {
    const auto tiles = ctx.tiles();
    const auto& est = ctx.cost_estimates();
    std::vector<double> cost(tiles.size());
    for (std::size_t i = 0; i < tiles.size(); ++i)
      cost[i] = est.empty() ? static_cast<double>(tiles[i].area()) : est[i];
    std::vector<std::size_t> order(tiles.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });
    std::atomic<std::size_t> next{0};
    ctx.run_workers([&](int w) {
      while (!ctx.cancelled()) {
        const std::size_t i = next.fetch_add(1, std::memory_order_relaxed);
        if (i >= order.size()) return;
        ctx.run_task(w, tiles[order[i]]);
      }
    });
  }
};

}  // namespace

sched::PolicyInfo detail::priority_points_info() {
  return {"priority-points",
          "tiles sorted by estimated points (largest first), taken dynamically (LPT list scheduling)",
          {},
          "one tile; never splits",
          "no: the order is fixed (cost, then tile index), the worker that takes each tile is not",
          "lock-free: one atomic index into the sorted order",
          "LPT scheduling (Graham 1969); the thesis's future work",
          [](const sched::ParamValues&) { return std::make_unique<PriorityPointsPolicy>(); },
          {}};
}

}  // namespace parz::policies
