// Rank-level strategies: which rank renders which tile when one frame runs on R
// MPI ranks, each scheduling its own tiles over its threads with any registry policy. A
// strategy is a plan, computed identically on every rank from the tiles and the renderer's
// cost estimates: an initial list per rank, and a pool that rank 0 serves in batches, in
// order, to whichever rank asks first (a rank asks once its list is done). So one engine runs
// every strategy, and the simulator can play the same plans without MPI. No MPI here: this
// module depends on parz::scheduling only.
#pragma once
#include <cstddef>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "parz/scheduling/rect.hpp"
#include "parz/scheduling/registry.hpp"

namespace parz::dist {

/// What a strategy decided: tile indices into the frame's tile list.
struct RankPlan {
  std::vector<std::vector<std::size_t>> initial;  ///< per rank, rendered first, in this order
  std::vector<std::size_t> pool;                  ///< served by rank 0 in this order
  std::size_t batch = 1;  ///< tiles per request and per thread of the asking rank (a rank of T threads takes batch x T)
};

struct StrategyInfo {
  std::string name;
  std::string description;  ///< one line
  std::vector<sched::ParamSpec> params;
  std::string origin;
  /// tiles, their cost estimates (empty when the renderer has none: tile area is used), ranks
  std::function<RankPlan(std::span<const sched::Rect>, std::span<const double>, int, const sched::ParamValues&)> plan;
};

/// A strategy resolved from "name" or "name:key=value,...".
struct Strategy {
  const StrategyInfo* info = nullptr;
  sched::ParamValues params;
  std::string spec() const;  ///< "name" or "name:k=v,..." with every parameter
  RankPlan plan(std::span<const sched::Rect> tiles, std::span<const double> estimates, int ranks) const;
};

class StrategyRegistry {
 public:
  void add(StrategyInfo info);
  const std::vector<StrategyInfo>& all() const { return entries_; }
  std::vector<std::string> names() const;
  /// Throws sched::PolicyError naming the valid strategies, parameters and ranges.
  Strategy resolve(std::string_view spec) const;
  std::string help() const;

 private:
  std::vector<StrategyInfo> entries_;
};

/// static, dynamic, cost-lpt.
const StrategyRegistry& builtin_strategies();

/// Every tile exactly once across the plan's lists and pool (the invariant the tests check).
bool plan_covers(const RankPlan& plan, std::size_t tiles);

}  // namespace parz::dist
