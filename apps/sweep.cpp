// Sweep specs: parsing with JSON-path errors, expansion into runs, run keys.
#include "sweep.hpp"
#include "defaults.hpp"

#include <cstdio>
#include <map>

#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"

namespace parz::app {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) { throw parz::InputError(path + ": " + what); }

void known_keys(const json& j, const std::string& path, const std::vector<std::string>& keys) {
  for (const auto& [k, v] : j.items()) {
    (void)v;
    if (std::find(keys.begin(), keys.end(), k) == keys.end()) {
      std::string list;
      for (const auto& x : keys) list += (list.empty() ? "" : ", ") + x;
      fail(path.empty() ? k : path + "." + k, "unknown key (valid: " + list + ")");
    }
  }
}

const json& array_of(const json& spec, const char* key, bool required) {
  static const json empty = json::array();
  if (!spec.contains(key)) {
    if (required) fail(key, "missing (give an array)");
    return empty;
  }
  const json& a = spec[key];
  if (!a.is_array() || (required && a.empty())) fail(key, "must be a non-empty array");
  return a;
}

std::uint64_t saturating_mul(std::uint64_t a, std::uint64_t b) {
  if (a == 0 || b == 0) return 0;
  return a > (std::uint64_t{1} << 62) / b ? std::uint64_t{1} << 62 : a * b;
}

std::string count_text(std::uint64_t n) { return n >= std::uint64_t{1} << 62 ? "more than 4.6e18" : std::to_string(n); }

/// "name", "name:k=v,..." or {"policy": name, "params": {k: v}, "grid": {k: [v, ...]}}:
/// the resolved specs (every parameter, defaults included), in grid order.
std::vector<std::pair<std::string, std::string>> expand_policy(const json& p, const std::string& path) {
  const auto& reg = policies::builtin_registry();
  auto resolve = [&](const std::string& spec, const std::string& where) -> std::pair<std::string, std::string> {
    try {
      const auto [info, values] = reg.parse_spec(spec);
      return {info->name, values.str()};
    } catch (const sched::PolicyError& e) {
      fail(where, e.what());
    }
  };
  if (p.is_string()) return {resolve(p.get<std::string>(), path)};
  if (!p.is_object()) fail(path, "must be a policy spec string or an object {\"policy\", \"params\", \"grid\"}");
  known_keys(p, path, {"policy", "params", "grid"});
  if (!p.contains("policy") || !p["policy"].is_string()) fail(path + ".policy", "missing (a policy name)");
  std::string base = p["policy"].get<std::string>();
  std::vector<std::string> fixed;
  auto value_text = [&](const json& v, const std::string& where) {
    if (v.is_boolean()) return std::string(v.get<bool>() ? "1" : "0");
    if (!v.is_number()) fail(where, "must be a number or boolean");
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v.get<double>());
    return std::string(buf);
  };
  if (p.contains("params")) {
    if (!p["params"].is_object()) fail(path + ".params", "must be an object {name: value}");
    for (const auto& [k, v] : p["params"].items()) fixed.push_back(k + "=" + value_text(v, path + ".params." + k));
  }
  std::string fixed_text;
  for (const auto& f : fixed) fixed_text += (fixed_text.empty() ? "" : ",") + f;
  resolve(fixed_text.empty() ? base : base + ":" + fixed_text, path);  // the name and fixed parameters, before any grid
  std::vector<std::vector<std::string>> axes;
  std::uint64_t count = 1;
  if (p.contains("grid")) {
    if (!p["grid"].is_object()) fail(path + ".grid", "must be an object {name: [values]}");
    for (const auto& [k, vals] : p["grid"].items()) {
      if (!vals.is_array() || vals.empty()) fail(path + ".grid." + k, "must be a non-empty array of values");
      std::vector<std::string> axis;
      for (std::size_t i = 0; i < vals.size(); ++i) {
        const std::string where = path + ".grid." + k + "[" + std::to_string(i) + "]";
        axis.push_back(k + "=" + value_text(vals[i], where));
        // each value checked alone (unknown parameters and ranges), so that a bad one is
        // named before the product of the axes is built
        const std::string one = fixed_text.empty() ? axis.back() : fixed_text + "," + axis.back();
        resolve(base + ":" + one, where);
      }
      count = saturating_mul(count, axis.size());
      axes.push_back(std::move(axis));
    }
  }
  if (count > kMaxSweepRuns)
    fail(path + ".grid", "expands to " + count_text(count) + " parameter combinations, more than the " +
                             std::to_string(kMaxSweepRuns) + " runs a sweep may have");
  std::vector<std::string> combos = {""};
  for (const auto& axis : axes) {
    std::vector<std::string> next;
    for (const auto& c : combos)
      for (const auto& v : axis) next.push_back(c.empty() ? v : c + "," + v);
    combos = std::move(next);
  }
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& c : combos) {
    std::string params = fixed_text;
    if (!c.empty()) params += (params.empty() ? "" : ",") + c;
    out.push_back(resolve(params.empty() ? base : base + ":" + params, path));
  }
  return out;
}

bool matches(const json& ex, const SweepRun& r) {
  for (const auto& [k, v] : ex.items()) {
    if (k == "scene" && v != r.scene) return false;
    if (k == "policy" && v != r.policy) return false;
    if (k == "threads" && v != r.threads) return false;
    if (k == "tiles" && v != r.tiles) return false;
    if (k == "mode" && v != r.mode) return false;
  }
  return true;
}

}  // namespace

json SweepRun::config() const {
  json c = {{"scene", scene},     {"set", set},     {"policy", policy}, {"params", params},
            {"threads", threads}, {"tiles", tiles}, {"mode", mode},     {"repeat", repeat}};
  if (!profile.empty()) c["profile"] = profile;  // only when given: the keys of specs without one are unchanged
  return c;
}

std::string SweepRun::key() const {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a 64
  for (unsigned char c : config().dump()) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

void check_result_line(const json& j, const std::string& where) {
  auto bad = [&](const std::string& what) { throw parz::InputError(where + ": " + what); };
  if (!j.is_object()) bad("not a JSON object");
  if (!j.contains("key") || !j["key"].is_string()) bad("'key' missing or not a string");
  const std::string key = j["key"].get<std::string>();
  if (key.size() != 16 || key.find_first_not_of("0123456789abcdef") != std::string::npos)
    bad("'key' must be 16 hex digits, not '" + parz::short_text(key) + "'");
  if (!j.contains("counters") || !j["counters"].is_object()) bad("'counters' missing or not an object");
  for (const auto& [k, v] : j["counters"].items())
    if (!v.is_number()) bad("counters." + parz::short_text(k) + " must be a number");
  for (const char* k : kResultMetrics)
    if (!j.contains(k) || !j[k].is_number()) bad(std::string("'") + k + "' missing or not a number");
}

std::vector<json> parse_results(std::string_view text, const std::string& name, std::size_t& end) {
  std::vector<json> out;
  std::size_t pos = 0, line_no = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string_view::npos) break;  // no newline: torn
    ++line_no;
    const std::string where = name + ":" + std::to_string(line_no);
    const std::string_view line = text.substr(pos, nl - pos);
    if (line.find_first_not_of(" \t\r") == std::string_view::npos)
      throw parz::InputError(
          where + ": blank line (results.jsonl has one run per line; remove it, or the runs after it would be lost)");
    json j = parz::parse_json(line, where);
    check_result_line(j, where);
    out.push_back(std::move(j));
    pos = nl + 1;
  }
  end = pos;
  return out;
}

const std::vector<std::string>& sweep_csv_columns() {
  static const std::vector<std::string> c = [] {
    std::vector<std::string> cols = {"key", "scene", "set", "policy", "params", "threads", "tiles", "mode", "repeat"};
    cols.insert(cols.end(), std::begin(kResultMetrics), std::end(kResultMetrics));  // the metrics every line has
    for (const char* k : {"points", "faces", "fragments", "segments", "identical", "tiling_work_s", "common_bound_s",
                          "bound_binds", "makespan_over_common_bound", "redundant_work_s"})
      cols.push_back(k);
    return cols;
  }();
  return c;
}

SweepSpec parse_sweep_spec(const json& spec, const fs::path& dir) {
  if (!spec.is_object()) fail("spec", "must be a JSON object");
  known_keys(spec, "",
             {"scenes", "policies", "threads", "tiles", "repeat", "mode", "exclude", "images", "emulate_scale",
              "accept_model_error"});
  SweepSpec out;
  // mode
  std::string mode = "real";
  if (spec.contains("mode")) {
    if (!spec["mode"].is_string()) fail("mode", "must be \"real\", \"simulated\" or \"emulated\"");
    mode = spec["mode"].get<std::string>();
    if (mode != "real" && mode != "simulated" && mode != "emulated")
      fail("mode", "unknown mode '" + mode + "' (valid: real, simulated, emulated)");
  }
  if (spec.contains("images")) {
    if (!spec["images"].is_boolean()) fail("images", "must be true or false");
    out.images = spec["images"].get<bool>();
  }
  if (spec.contains("emulate_scale")) {
    if (!spec["emulate_scale"].is_number() || spec["emulate_scale"].get<double>() < 1 ||
        spec["emulate_scale"].get<double>() > 1e6)
      fail("emulate_scale", "must be a number in 1..1e6");
    out.emulate_scale = spec["emulate_scale"].get<double>();
  }
  if (spec.contains("accept_model_error")) {
    if (!spec["accept_model_error"].is_boolean()) fail("accept_model_error", "must be true or false");
    out.accept_model_error = spec["accept_model_error"].get<bool>();
  }
  int repeat = 1;
  if (spec.contains("repeat")) {
    if (!spec["repeat"].is_number_integer() || spec["repeat"].get<long long>() < 1 ||
        spec["repeat"].get<long long>() > 1000)
      fail("repeat", "must be an integer in 1..1000");
    repeat = spec["repeat"].get<int>();
  }
  // scenes
  struct SceneEntry {
    std::string file;
    fs::path path;
    json set;
    std::string profile;  // a profile to simulate on instead of measuring one
    fs::path profile_path;
  };
  std::vector<SceneEntry> scenes;
  const json& sc = array_of(spec, "scenes", true);
  for (std::size_t i = 0; i < sc.size(); ++i) {
    const std::string path = "scenes[" + std::to_string(i) + "]";
    SceneEntry e;
    e.set = json::object();
    if (sc[i].is_string()) {
      e.file = sc[i].get<std::string>();
    } else if (sc[i].is_object()) {
      known_keys(sc[i], path, {"file", "set", "profile"});
      if (!sc[i].contains("file") || !sc[i]["file"].is_string()) fail(path + ".file", "missing (a scene file)");
      e.file = sc[i]["file"].get<std::string>();
      if (sc[i].contains("set")) {
        if (!sc[i]["set"].is_object()) fail(path + ".set", "must be an object {\"key.path\": value}");
        e.set = sc[i]["set"];
      }
      if (sc[i].contains("profile")) {
        if (!sc[i]["profile"].is_string()) fail(path + ".profile", "must be a PROFILE.json file name");
        if (mode == "real")
          fail(path + ".profile", "a profile prices simulated and emulated runs; this sweep's mode is real");
        e.profile = sc[i]["profile"].get<std::string>();
        e.profile_path = fs::path(e.profile).is_absolute() ? fs::path(e.profile) : dir / e.profile;
        std::error_code pec;
        if (!fs::is_regular_file(e.profile_path, pec))
          fail(path + ".profile", "profile file '" + e.profile_path.string() + "' not found or not a regular file");
      }
    } else {
      fail(path, "must be a scene file name or {\"file\", \"set\"}");
    }
    e.path = fs::path(e.file).is_absolute() ? fs::path(e.file) : dir / e.file;
    std::error_code ec;
    if (!fs::exists(e.path, ec)) fail(path, "scene file '" + e.path.string() + "' not found");
    if (!fs::is_regular_file(e.path, ec)) fail(path, "scene file '" + e.path.string() + "' is not a regular file");
    scenes.push_back(std::move(e));
  }
  out.scenes = scenes.size();
  // policies
  struct PolicyEntry {
    std::string name, params;
    std::size_t index;  // which policies[] entry
  };
  std::vector<PolicyEntry> policies;
  const json& pl = array_of(spec, "policies", true);
  for (std::size_t i = 0; i < pl.size(); ++i) {
    for (auto& [name, params] : expand_policy(pl[i], "policies[" + std::to_string(i) + "]")) {
      policies.push_back({std::move(name), std::move(params), i});
      if (policies.size() > kMaxSweepRuns)
        fail("policies", "more than the " + std::to_string(kMaxSweepRuns) + " runs a sweep may have");
    }
  }
  // threads
  std::vector<int> threads;
  const json& th = array_of(spec, "threads", true);
  for (std::size_t i = 0; i < th.size(); ++i) {
    const int max = mode == "emulated" ? analysis::kMaxEmulatedThreads : sched::Executor::kMaxThreads;
    if (!th[i].is_number_integer() || th[i].get<long long>() < 1 || th[i].get<long long>() > max)
      fail("threads[" + std::to_string(i) + "]", "must be an integer in 1.." + std::to_string(max) +
                                                     (mode == "emulated" ? " (emulation runs real threads)" : ""));
    if (mode == "real" && th[i].get<int>() > 64)
      fail("threads[" + std::to_string(i) + "]", "real runs take at most 64 threads; use mode \"simulated\" beyond");
    threads.push_back(th[i].get<int>());
  }
  // tilings
  std::vector<std::pair<std::string, sched::TileSpec>> tilings;
  const json& tl = spec.contains("tiles") ? array_of(spec, "tiles", true) : json::array({defaults::kTiles});
  for (std::size_t i = 0; i < tl.size(); ++i) {
    const std::string path = "tiles[" + std::to_string(i) + "]";
    if (!tl[i].is_string()) fail(path, "must be \"CxR\" (tile count), or \"WxHpx\" or \"tile:WxH\" (pixel size)");
    const std::string t = tl[i].get<std::string>();
    try {
      tilings.push_back({t, sched::TileSpec::from_text(t)});
    } catch (const UsageError& e) {
      fail(path, e.what());
    }
  }
  // excludes
  const json& ex = array_of(spec, "exclude", false);
  for (std::size_t i = 0; i < ex.size(); ++i) {
    const std::string path = "exclude[" + std::to_string(i) + "]";
    if (!ex[i].is_object() || ex[i].empty())
      fail(path, "must be a non-empty object of scene, policy, threads, tiles, mode");
    known_keys(ex[i], path, {"scene", "policy", "threads", "tiles", "mode"});
  }
  // counted before anything is built: a product of 10^12 must be refused, not allocated
  std::uint64_t product = saturating_mul(scenes.size(), policies.size());
  for (std::uint64_t f : {std::uint64_t(threads.size()), std::uint64_t(tilings.size()), std::uint64_t(repeat)})
    product = saturating_mul(product, f);
  if (product > kMaxSweepRuns)
    fail("spec", "expands to " + count_text(product) +
                     " runs (scenes x policies x threads x tiles x repeat), more than the " +
                     std::to_string(kMaxSweepRuns) + " a sweep may have; split it into several specs");
  std::map<std::string, std::string> origin_of;  // run key -> the entries that made it
  for (std::size_t s = 0; s < scenes.size(); ++s)
    for (const auto& pe : policies)
      for (std::size_t ti = 0; ti < threads.size(); ++ti)
        for (std::size_t li = 0; li < tilings.size(); ++li)
          for (int r = 0; r < repeat; ++r) {
            SweepRun run;
            run.scene = scenes[s].file;
            run.scene_path = scenes[s].path;
            run.set = scenes[s].set;
            run.policy = pe.name;
            run.params = pe.params;
            run.threads = threads[ti];
            run.tiles = tilings[li].first;
            run.tile_spec = tilings[li].second;
            run.mode = mode;
            run.repeat = r;
            run.scene_index = s;
            run.profile = scenes[s].profile;
            run.profile_path = scenes[s].profile_path;
            bool excluded = false;
            for (const auto& e : ex) excluded = excluded || matches(e, run);
            if (excluded) continue;
            const std::string origin = "scenes[" + std::to_string(s) + "], policies[" + std::to_string(pe.index) +
                                       "], threads[" + std::to_string(ti) + "], tiles[" + std::to_string(li) + "]";
            const auto [it, fresh] = origin_of.emplace(run.key(), origin);
            run.origin = origin;
            if (!fresh)
              fail(origin, "the same run as " + it->second + " (" + run.policy +
                               (run.params.empty() ? "" : ":" + run.params) + ", " + std::to_string(run.threads) +
                               (run.threads == 1 ? " thread" : " threads") + ", tiles " + run.tiles +
                               "): remove the duplicate entry");
            out.runs.push_back(std::move(run));
          }
  if (out.runs.empty())
    fail("exclude", "removes every one of the " + std::to_string(product) + " runs: nothing to run");
  return out;
}

}  // namespace parz::app
