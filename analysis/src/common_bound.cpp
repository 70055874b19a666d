#include "parz/analysis/common_bound.hpp"

#include <algorithm>

namespace parz::analysis {

double CommonBound::bound_s() const { return std::max(tiling_work_s / std::max(threads, 1), indivisible_s); }

const char* CommonBound::binds() const {
  return indivisible_s > tiling_work_s / std::max(threads, 1) ? "indivisible unit" : "work/P";
}

CommonBound common_bound(const Profile& profile, std::span<const sched::Rect> tiles, int threads) {
  CommonBound b;
  b.threads = threads;
  for (const auto& t : tiles) {
    if (t.empty()) continue;
    b.tiling_work_s += profile.task_overhead_s + profile.predict_s(t);
    for (int y = t.y0; y < t.y1; ++y)
      b.indivisible_s = std::max(b.indivisible_s, profile.task_overhead_s + profile.predict_s(t.rows(y, y + 1)));
  }
  return b;
}

CommonBound at_threads(CommonBound bound, int threads) {
  bound.threads = threads;
  return bound;
}

void add_common_bound(nlohmann::json& run, const CommonBound& b, const char* source) {
  const double bound = b.bound_s();
  run["tiling_work_s"] = b.tiling_work_s;
  run["indivisible_s"] = b.indivisible_s;
  run["common_bound_s"] = bound;
  run["bound_binds"] = b.binds();
  run["makespan_over_common_bound"] = bound > 0 ? run.at("makespan_s").get<double>() / bound : 1.0;
  run["redundant_work_s"] = run.at("work_s").get<double>() - b.tiling_work_s;
  run["bound_source"] = source;
}

}  // namespace parz::analysis
