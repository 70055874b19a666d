#include "parz/analysis/run_check.hpp"
#include "parz/base/error.hpp"

#include <cmath>
#include <stdexcept>

namespace parz::analysis {
namespace {
using nlohmann::json;

constexpr double kMaxSeconds = 1e9;

class Checker {
 public:
  explicit Checker(const std::string& source) : source_(source) {}

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw InputError(source_ + ": " + key + ": " + what);
  }

  /// A finite number (negative allowed only where `min` allows).
  // Seconds lie within +-1e9 (30 years) and counts within 1e18: beyond, the report's
  // differences and ratios overflow to Inf and NaN.
  double number(const json& v, const std::string& key, double min = -1e9, double max = 1e18) const {
    if (!v.is_number()) fail(key, "must be a number, not " + kind(v));
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < min || d > max)
      fail(key, "must be a finite number in " + text(min) + ".." + text(max) + ", not " + v.dump());
    return d;
  }
  long long integer(const json& v, const std::string& key, long long min, long long max,
                    const std::string& why = {}) const {
    if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<unsigned long long>() > 1ULL << 62))
      fail(key, "must be an integer in " + std::to_string(min) + ".." + std::to_string(max) + why + ", not " +
                    (v.is_number() ? v.dump() : kind(v)));
    const long long i = v.get<long long>();
    if (i < min || i > max)
      fail(key, "must be an integer in " + std::to_string(min) + ".." + std::to_string(max) + why + ", not " +
                    std::to_string(i));
    return i;
  }
  void string(const json& run, const char* key) const {
    if (run.contains(key) && !run[key].is_string()) fail(key, "must be a string, not " + kind(run[key]));
  }
  void optional_number(const json& obj, const std::string& prefix, const char* key, double min = -1e9,
                       double max = 1e18) const {
    if (obj.contains(key)) number(obj[key], prefix + key, min, max);
  }
  const json& array(const json& v, const std::string& key) const {
    if (!v.is_array()) fail(key, "must be an array, not " + kind(v));
    return v;
  }
  const json& object(const json& v, const std::string& key) const {
    if (!v.is_object()) fail(key, "must be an object, not " + kind(v));
    return v;
  }
  void counters(const json& c, const std::string& key) const {
    object(c, key);
    for (const auto& [k, v] : c.items()) number(v, key + "." + k, 0);
  }
  /// [x0, y0, x1, y1], integers, x0 <= x1 <= width, y0 <= y1 <= height.
  void rect(const json& r, const std::string& key, long long width, long long height) const {
    array(r, key);
    if (r.size() != 4) fail(key, "must be [x0, y0, x1, y1] (4 integers), not " + std::to_string(r.size()) + " values");
    const std::string w = " (the image's width)", h = " (the image's height)";
    const long long x0 = integer(r[0], key + "[0]", 0, width, w), y0 = integer(r[1], key + "[1]", 0, height, h);
    integer(r[2], key + "[2]", x0, width, w);
    integer(r[3], key + "[3]", y0, height, h);
  }

 private:
  static std::string kind(const json& v) { return v.type_name(); }
  static std::string text(double d) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", d);
    return b;
  }
  const std::string& source_;
};

}  // namespace

void check_run_record(const json& run, const std::string& source) {
  const Checker c(source);
  if (!run.is_object()) c.fail("record", "must be a JSON object");
  for (const char* k : {"policy", "params", "mode", "tiles", "scene", "distribute"}) c.string(run, k);
  if (!run.contains("makespan_s")) c.fail("makespan_s", "missing");
  c.number(run["makespan_s"], "makespan_s", 0, kMaxSeconds);
  for (const char* k : {"frame_s", "prepare_s", "setup_host_s", "teardown_host_s", "work_s", "lower_bound_s",
                        "tiling_work_s", "indivisible_s", "common_bound_s"})
    c.optional_number(run, "", k, 0, kMaxSeconds);
  c.optional_number(run, "", "redundant_work_s", -kMaxSeconds, kMaxSeconds);
  c.optional_number(run, "", "makespan_over_common_bound", 0);
  c.string(run, "bound_binds");
  c.string(run, "bound_source");
  for (const char* k : {"efficiency", "makespan_over_lb", "imbalance_max_over_mean", "relative_imbalance", "splits",
                        "steals", "shares"})
    c.optional_number(run, "", k, 0);
  long long workers = 1;
  if (run.contains("threads")) workers = c.integer(run["threads"], "threads", 1, kMaxRecordWorkers);
  if (run.contains("threads_per_rank")) {
    const long long per = c.integer(run["threads_per_rank"], "threads_per_rank", 1, workers, " (the run's threads)");
    if ((workers + per - 1) / per > 1024) c.fail("threads_per_rank", "gives more than 1024 ranks");
  }
  long long width = kMaxRecordSide, height = kMaxRecordSide;
  if (run.contains("image")) {
    const json& im = c.object(run["image"], "image");
    if (im.contains("width")) width = c.integer(im["width"], "image.width", 1, kMaxRecordSide);
    if (im.contains("height")) height = c.integer(im["height"], "image.height", 1, kMaxRecordSide);
  }
  if (run.contains("counters")) c.counters(run["counters"], "counters");
  if (run.contains("model")) {  // a simulated run's trust: the model's errors
    const json& m = c.object(run["model"], "model");
    c.string(m, "profile");
    for (const char* k : {"margin_px", "fit_median_rel_err", "fit_p90_rel_err"}) c.optional_number(m, "model.", k, 0);
    if (m.contains("held_out") && !m["held_out"].is_null()) {
      const json& h = c.object(m["held_out"], "model.held_out");
      for (const char* k : {"tilings", "worst_median_rel_err", "worst_p90_rel_err"})
        c.optional_number(h, "model.held_out.", k, 0);
      if (h.contains("warning") && !h["warning"].is_string()) c.fail("model.held_out.warning", "must be a string");
    }
    if (m.contains("kind") && !m["kind"].is_string()) c.fail("model.kind", "must be a string");
    if (m.contains("probe_score") && !m["probe_score"].is_null()) c.optional_number(m, "model.", "probe_score", 0);
    if (m.contains("probes") && !m["probes"].is_null()) {
      const json& ps = c.array(m["probes"], "model.probes");
      for (std::size_t i = 0; i < ps.size(); ++i) {
        const std::string k = "model.probes[" + std::to_string(i) + "]";
        c.object(ps[i], k);
        if (!ps[i].contains("group") || !ps[i]["group"].is_string()) c.fail(k + ".group", "must be a string");
        for (const char* f : {"median_rel_err", "p90_rel_err"}) c.optional_number(ps[i], k + ".", f, 0);
      }
    }
    if (m.contains("synchronisation") && !m["synchronisation"].is_null())
      c.object(m["synchronisation"], "model.synchronisation");
  }
  if (run.contains("workers")) {
    const json& ws = c.array(run["workers"], "workers");
    for (std::size_t i = 0; i < ws.size(); ++i) {
      const std::string k = "workers[" + std::to_string(i) + "]";
      c.object(ws[i], k);
      for (const char* f : {"busy_s", "idle_s"}) c.optional_number(ws[i], k + ".", f, 0, kMaxSeconds);
      c.optional_number(ws[i], k + ".", "tasks", 0);
    }
  }
  if (!run.contains("tasks")) c.fail("tasks", "missing");
  const json& tasks = c.array(run["tasks"], "tasks");
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const std::string k = "tasks[" + std::to_string(i) + "]";
    const json& t = c.object(tasks[i], k);
    if (!t.contains("rect")) c.fail(k + ".rect", "missing");
    c.rect(t["rect"], k + ".rect", width, height);
    if (t.contains("worker")) c.integer(t["worker"], k + ".worker", 0, workers - 1, " (the run's threads - 1)");
    const double a = t.contains("start_s") ? c.number(t["start_s"], k + ".start_s", -kMaxSeconds, kMaxSeconds) : 0;
    if (t.contains("end_s")) c.number(t["end_s"], k + ".end_s", a, kMaxSeconds);
    if (t.contains("counters")) c.counters(t["counters"], k + ".counters");
  }
  if (run.contains("events")) {
    const json& ev = c.array(run["events"], "events");
    for (std::size_t i = 0; i < ev.size(); ++i) {
      const std::string k = "events[" + std::to_string(i) + "]";
      const json& e = c.object(ev[i], k);
      if (e.contains("kind") && !e["kind"].is_string()) c.fail(k + ".kind", "must be a string");
      if (e.contains("worker")) c.integer(e["worker"], k + ".worker", 0, workers - 1, " (the run's threads - 1)");
      if (e.contains("other")) c.integer(e["other"], k + ".other", -1, workers - 1, " (-1 or a worker)");
      if (e.contains("rect")) c.rect(e["rect"], k + ".rect", width, height);
      if (e.contains("t_s")) c.number(e["t_s"], k + ".t_s", -kMaxSeconds, kMaxSeconds);
    }
  }
  if (run.contains("runs_makespan_s")) {
    const json& r = c.array(run["runs_makespan_s"], "runs_makespan_s");
    for (std::size_t i = 0; i < r.size(); ++i)
      c.number(r[i], "runs_makespan_s[" + std::to_string(i) + "]", 0, kMaxSeconds);
  }
}

}  // namespace parz::analysis
