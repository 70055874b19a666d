#include "parz/analysis/report.hpp"

namespace parz::analysis {

nlohmann::json counters_json(const sched::Counters& c) {
  return {{"points", c.points},
          {"faces", c.faces},
          {"fragments", c.fragments},
          {"segments", c.segments},
          {"early_terminated", c.early_terminated}};
}

nlohmann::json frame_json(const sched::Trace& trace, const FrameMetrics& m, double extra_prepare_s) {
  nlohmann::json j;
  j["frame_s"] = m.frame_s + extra_prepare_s;
  j["prepare_s"] = m.prepare_s + extra_prepare_s;
  j["setup_host_s"] = trace.setup_host_s;
  j["teardown_host_s"] = trace.teardown_host_s;
  j["makespan_s"] = m.makespan_s;
  j["work_s"] = m.work_s;
  j["lower_bound_s"] = m.lower_bound_s;
  j["efficiency"] = m.efficiency;
  j["makespan_over_lb"] = m.makespan_over_lb;
  j["imbalance_max_over_mean"] = m.imbalance_max_over_mean;
  j["relative_imbalance"] = m.relative_imbalance;
  j["splits"] = m.splits;
  j["steals"] = m.steals;
  j["shares"] = m.shares;
  j["counters"] = counters_json(m.counters);
  j["workers"] = nlohmann::json::array();
  for (const auto& w : m.workers)
    j["workers"].push_back({{"busy_s", w.busy_s}, {"idle_s", w.idle_s}, {"tasks", w.tasks}});
  j["tasks"] = nlohmann::json::array();
  for (const auto& t : trace.tasks) {
    if (t.rect.empty()) continue;  // a task stopped before its first band rendered nothing
    j["tasks"].push_back({{"rect", {t.rect.x0, t.rect.y0, t.rect.x1, t.rect.y1}},
                          {"worker", t.worker},
                          {"start_s", t.start_s - trace.work_begin_s},
                          {"end_s", t.end_s - trace.work_begin_s},
                          {"counters", counters_json(t.counters)}});
  }
  j["events"] = nlohmann::json::array();
  for (const auto& e : trace.events)
    j["events"].push_back({{"kind", std::string(sched::to_string(e.kind))},
                           {"worker", e.worker},
                           {"other", e.other},
                           {"rect", {e.rect.x0, e.rect.y0, e.rect.x1, e.rect.y1}},
                           {"t_s", e.t_s - trace.work_begin_s}});
  return j;
}

nlohmann::json run_record(const sched::Trace& trace, const sched::Policy& policy, const RunContext& c,
                          double extra_prepare_s) {
  nlohmann::json j = frame_json(trace, frame_metrics(trace), extra_prepare_s);
  j["mode"] = c.mode;
  j["scene"] = c.scene;
  j["policy"] = policy.name();
  j["params"] = policy.params();
  j["threads"] = trace.threads;
  j["tiles"] = c.tiles.str();
  j["tile_count"] = c.tile_count;
  j["image"] = {{"width", c.width}, {"height", c.height}};
  return j;
}

const std::vector<std::string>& report_keys() {
  static const std::vector<std::string> keys = {"mode", "scene", "policy", "threads", "tiles", "image"};
  return keys;
}

}  // namespace parz::analysis
