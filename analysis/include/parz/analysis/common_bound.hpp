// One bound for every policy on a tiling, so that runs can be ranked (design §5).
// A run's own bound, max(work / P, its longest task), moves with the policy's own splitting:
// a policy that splits finely meets it at P = 256 while far slower than one that does not,
// and every run then reads makespan/LB = 1.000. The common bound is what no schedule of the
// tiling's tiles beats, whatever the policy:
//   - work/P: the tiling's whole tiles, each one task on one thread, over P (splitting only
//     adds work: the shaft of every piece is swept again);
//   - the indivisible unit: the costliest single row of any tile as a task of its own (no
//     built-in policy cuts a piece thinner than min_rows >= 1 rows, and a row cannot be split).
// The bound is the larger of the two, and `binds` says which. Work the policy did beyond the
// tiling's is its redundant work: the price of its splitting.
#pragma once
#include <nlohmann/json.hpp>

#include <span>
#include <string>

#include "parz/analysis/cost_model.hpp"
#include "parz/scheduling/rect.hpp"

namespace parz::analysis {

struct CommonBound {
  double tiling_work_s = 0;  ///< the whole tiles' single-thread seconds, summed
  double indivisible_s = 0;  ///< the costliest unit no policy can split (one row of a tile)
  int threads = 1;
  double bound_s() const;     ///< max(tiling_work_s / threads, indivisible_s)
  const char* binds() const;  ///< "work/P" or "indivisible unit"
};

/// The bound of `tiles` at `threads` workers, priced by `profile` as the simulator charges a
/// task (the framework's task overhead included).
CommonBound common_bound(const Profile& profile, std::span<const sched::Rect> tiles, int threads);
/// The same bound at another worker count (the tiling's prices computed once).
CommonBound at_threads(CommonBound bound, int threads);

/// The run.json keys of the bound beside a run's own metrics: tiling_work_s, indivisible_s,
/// common_bound_s, bound_binds, makespan_over_common_bound, redundant_work_s (work_s -
/// tiling_work_s) and bound_source ("modelled": priced by a profile; "measured": a real
/// reference frame). `run` must hold makespan_s and work_s.
void add_common_bound(nlohmann::json& run, const CommonBound& bound, const char* source = "modelled");

}  // namespace parz::analysis
