#include "parz/distributed/strategy.hpp"

#include <algorithm>
#include <numeric>
#include <queue>
#include <sstream>

namespace parz::dist {
namespace {

std::vector<double> costs_of(std::span<const sched::Rect> tiles, std::span<const double> est) {
  std::vector<double> c(tiles.size());
  for (std::size_t i = 0; i < tiles.size(); ++i)
    c[i] = est.size() == tiles.size() ? est[i] : static_cast<double>(tiles[i].area());
  return c;
}

/// static: contiguous blocks of the tile list, as equal in count as they can be.
RankPlan plan_static(std::span<const sched::Rect> tiles, std::span<const double>, int ranks,
                     const sched::ParamValues&) {
  RankPlan p;
  p.initial.resize(static_cast<std::size_t>(ranks));
  const std::size_t n = tiles.size(), r = static_cast<std::size_t>(ranks);
  for (std::size_t k = 0; k < r; ++k)
    for (std::size_t i = n * k / r; i < n * (k + 1) / r; ++i) p.initial[k].push_back(i);
  return p;
}

/// dynamic: every tile in the pool, served in list order, `batch` at a time.
RankPlan plan_dynamic(std::span<const sched::Rect> tiles, std::span<const double>, int ranks,
                      const sched::ParamValues& v) {
  RankPlan p;
  p.initial.resize(static_cast<std::size_t>(ranks));
  p.pool.resize(tiles.size());
  std::iota(p.pool.begin(), p.pool.end(), std::size_t{0});
  p.batch = static_cast<std::size_t>(v.integer("batch"));
  return p;
}

/// cost-lpt: the tiles by estimated cost, largest first; the first (1 - reserve) of the
/// estimated work placed by LPT (each to the rank with the least so far), the rest, the
/// smallest tiles, served from the pool largest first, one tile per thread, to whichever rank
/// finishes first: the estimates place the bulk, and the pool absorbs their error.
RankPlan plan_cost(std::span<const sched::Rect> tiles, std::span<const double> est, int ranks,
                   const sched::ParamValues& v) {
  const auto cost = costs_of(tiles, est);
  std::vector<std::size_t> order(tiles.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost[a] > cost[b]; });
  const double total = std::accumulate(cost.begin(), cost.end(), 0.0);
  const double placed_work = (1 - v.real("reserve")) * total;
  RankPlan p;
  p.initial.resize(static_cast<std::size_t>(ranks));
  using Load = std::pair<double, int>;  // (load, rank): ties to the lower rank
  std::priority_queue<Load, std::vector<Load>, std::greater<>> load;
  for (int r = 0; r < ranks; ++r) load.push({0.0, r});
  double placed = 0;
  for (const std::size_t i : order) {
    if (placed >= placed_work && placed > 0) {
      p.pool.push_back(i);
      continue;
    }
    auto [l, r] = load.top();
    load.pop();
    p.initial[static_cast<std::size_t>(r)].push_back(i);
    load.push({l + cost[i], r});
    placed += cost[i];
  }
  p.batch = 1;
  return p;
}

}  // namespace

std::string Strategy::spec() const {
  const std::string p = params.str();
  return p.empty() ? info->name : info->name + ":" + p;
}

RankPlan Strategy::plan(std::span<const sched::Rect> tiles, std::span<const double> estimates, int ranks) const {
  RankPlan p = info->plan(tiles, estimates, std::max(1, ranks), params);
  p.batch = std::max<std::size_t>(1, p.batch);
  return p;
}

void StrategyRegistry::add(StrategyInfo info) {
  for (const auto& e : entries_)
    if (e.name == info.name) throw sched::PolicyError("strategy '" + info.name + "' registered twice");
  entries_.push_back(std::move(info));
}

std::vector<std::string> StrategyRegistry::names() const {
  std::vector<std::string> n;
  for (const auto& e : entries_) n.push_back(e.name);
  return n;
}

Strategy StrategyRegistry::resolve(std::string_view spec) const {
  const auto colon = spec.find(':');
  const std::string name(spec.substr(0, colon));
  const StrategyInfo* info = nullptr;
  for (const auto& e : entries_)
    if (e.name == name) info = &e;
  if (!info) {
    std::string valid;
    for (const auto& e : entries_) valid += (valid.empty() ? "" : ", ") + e.name;
    throw sched::PolicyError("unknown rank strategy '" + name + "' (valid: " + valid + ")");
  }
  const std::string_view text = colon == std::string_view::npos ? std::string_view{} : spec.substr(colon + 1);
  if (colon != std::string_view::npos && text.empty())
    throw sched::PolicyError("strategy '" + name + "': nothing after ':' (give key=value,... or no ':')");
  return {info, sched::parse_param_values("strategy", info->name, info->params, text)};
}

std::string StrategyRegistry::help() const {
  std::ostringstream o;
  for (const auto& e : entries_) {
    o << e.name << "\n  " << e.description << "\n";
    if (e.params.empty()) o << "  parameters: none\n";
    for (const auto& p : e.params) o << "  " << p.describe() << "\n";
    o << "  origin: " << e.origin << "\n";
  }
  return o.str();
}

const StrategyRegistry& builtin_strategies() {
  static const StrategyRegistry reg = [] {
    StrategyRegistry r;
    r.add({"static",
           "contiguous blocks of the tile list, one per rank, as equal in count as they can be",
           {},
           "the static image-space partition of sort-first renderers (e.g. IceT's tile assignment)",
           plan_static});
    r.add({"dynamic",
           "rank 0 serves batches of tiles in list order to whichever rank asks (the thesis's FIFO, over ranks)",
           {{"batch", sched::ParamType::integer, 4, 1, 1000000,
             "tiles per request per thread of the asking rank (a rank of T threads takes batch x T)"}},
           "the thesis's first-come-first-served tiles (PARZSweep), one level up",
           plan_dynamic});
    r.add({"cost-lpt",
           "tiles placed largest-first on the least loaded rank by the renderer's cost estimates (LPT), the "
           "smallest `reserve` of the estimated work kept back and served, one tile per thread of the asking rank, "
           "to whichever rank is free",
           {{"reserve", sched::ParamType::real, 0.2, 0.0, 1.0,
             "fraction of the estimated work (the smallest tiles) served dynamically"}},
           "Graham's LPT list scheduling (1969) on cost estimates, with a dynamic tail as in guided self-scheduling "
           "(Polychronopoulos and Kuck, 1987)",
           plan_cost});
    return r;
  }();
  return reg;
}

bool plan_covers(const RankPlan& plan, std::size_t tiles) {
  std::vector<int> seen(tiles, 0);
  auto mark = [&](std::size_t i) {
    if (i >= tiles) return false;
    return ++seen[i] == 1;
  };
  for (const auto& l : plan.initial)
    for (const auto i : l)
      if (!mark(i)) return false;
  for (const auto i : plan.pool)
    if (!mark(i)) return false;
  return std::all_of(seen.begin(), seen.end(), [](int s) { return s == 1; });
}

}  // namespace parz::dist
