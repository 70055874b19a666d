// `parzsweep simulate`: the registry's policies at many worker counts, in virtual time on a
// cost profile (or, with --emulate, on the real executor with a renderer that sleeps for the
// profile's costs). One run.json per case in --out, a summary table on stdout.
#include <cstdio>
#include <functional>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "commands.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/report.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "parz/sweep/error.hpp"
#include "parz/sweep/json_input.hpp"
#include "parz/sweep/scene.hpp"
#include "render_job.hpp"

namespace parz::app {
namespace fs = std::filesystem;
using nlohmann::json;

std::vector<std::string> parse_policy_list(const std::string& text) {
  const auto& reg = policies::builtin_registry();
  if (text == "all") return reg.names();
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = text.find(',', pos);
    const std::string item = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    if (item.empty()) throw sched::PolicyError("--policies: empty item in '" + text + "'");
    if (item.find('=') != std::string::npos && item.find(':') == std::string::npos) {
      if (out.empty()) throw sched::PolicyError("--policies: parameter '" + item + "' before any policy name");
      out.back() += "," + item;
    } else {
      out.push_back(item);
    }
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  for (const auto& spec : out) reg.create(spec);  // unknown names and parameters fail here, before any run
  return out;
}

std::vector<int> parse_thread_list(const std::string& text) {
  std::vector<int> out;
  std::size_t pos = 0;
  while (true) {
    const std::size_t comma = text.find(',', pos);
    const std::string item = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (item.empty() || used != item.size() || v < 1 || v > sched::Executor::kMaxThreads)
      throw std::invalid_argument("--threads: '" + item + "' is not a thread count in 1..1024");
    out.push_back(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out;
}

analysis::Profile read_profile(const std::string& path) {
  const json j = sweep::read_json_file(path);
  try {
    return analysis::Profile::from_json(j);
  } catch (const std::invalid_argument& e) {
    throw sweep::InputError(path + ": " + e.what());
  }
}

json simulated_run(const sched::Trace& trace, const sched::Policy& policy, const std::string& mode,
                   const std::string& source, const analysis::Profile& profile, const sched::TileSpec& tiles,
                   std::size_t tile_count) {
  json r = analysis::frame_json(trace, analysis::frame_metrics(trace));
  r["mode"] = mode;
  r["scene"] = source;
  r["policy"] = policy.name();
  r["params"] = policy.params();
  r["threads"] = trace.threads;
  r["tiles"] = tiles.str();
  r["tile_count"] = tile_count;
  r["image"] = {{"width", profile.width}, {"height", profile.height}};
  return r;
}

std::vector<json> simulate_runs(const analysis::Profile& profile, const std::string& source,
                                const std::vector<std::string>& specs, const std::vector<int>& threads,
                                const sched::TileSpec& tile_spec, bool emulate, double scale, std::uint64_t seed,
                                int frames, const std::function<void(const json&)>& each) {
  const auto tiles = sched::make_fitting_tiles(profile.width, profile.height, tile_spec);
  const auto& reg = policies::builtin_registry();
  std::vector<json> out;
  for (const auto& spec : specs)
    for (int p : threads) {
      auto policy = reg.create(spec);  // one object for all frames: policies may learn from the last
      sched::Trace trace;
      for (int f = 0; f < std::max(frames, 1); ++f) {
        if (emulate) {
          trace = analysis::emulate(*policy, profile, tiles, p, scale);
        } else {
          analysis::SimOptions o;
          o.seed = seed;
          trace = analysis::simulate(*policy, profile, tiles, p, o);
        }
      }
      json r = simulated_run(trace, *policy, emulate ? "emulated" : "simulated", source, profile, tile_spec, tiles.size());
      if (frames > 1) r["frames"] = frames;  // the record is the last frame's
      r["seed"] = seed;
      if (emulate) r["scale"] = scale;
      if (each) each(r);
      out.push_back(std::move(r));
    }
  return out;
}

int cmd_simulate(const SimulateArgs& a) {
  const auto specs = parse_policy_list(a.policies);
  const auto threads = parse_thread_list(a.threads);
  if (a.emulate)
    for (int p : threads)
      if (p > analysis::kMaxEmulatedThreads)  // before the profile is measured, not after
        throw std::invalid_argument("--emulate runs real threads: at most " + std::to_string(analysis::kMaxEmulatedThreads) +
                                    ", got " + std::to_string(p));
  if (a.out.empty()) throw sweep::OutputError("simulate: give --out DIR for the run.json files");
  analysis::Profile profile;
  std::string source;
  if (!a.profile.empty()) {
    profile = read_profile(a.profile);
    source = profile.source.empty() ? a.profile : profile.source;
  } else {
    json j = sweep::read_scene_json(a.scene);
    for (const auto& s : a.sets) sweep::apply_override(j, s);
    const RenderJob job(j, fs::absolute(a.scene).parent_path(), a.scene);
    std::fprintf(stderr, "simulate: profiling %s on one thread first (parzsweep profile --out saves it for reuse)\n",
                 a.scene.c_str());
    profile = job.profile({});
    source = a.scene;
  }
  fs::create_directories(a.out);
  const auto tiles = sched::make_fitting_tiles(profile.width, profile.height, a.tiles);
  const char* mode = a.emulate ? "emulated" : "simulated";
  char scale_note[64] = "";
  if (a.emulate) std::snprintf(scale_note, sizeof scale_note, ", sleeps scaled x%g", a.scale);
  std::printf("%s: %dx%d, tiles %s (%zu), %s on the cost profile%s\n", source.c_str(), profile.width, profile.height,
              a.tiles.str().c_str(), tiles.size(), mode, scale_note);
  std::printf("%-40s %6s %12s %12s %10s %10s %9s %7s %7s %7s\n", "policy", "P", "makespan ms", "LB ms", "mksp/LB",
              "efficiency", "speedup", "splits", "steals", "shares");
  simulate_runs(profile, source, specs, threads, a.tiles, a.emulate, a.scale, a.seed, a.frames, [&](const json& r) {
    const std::string params = r["params"].get<std::string>();
    const std::string label = r["policy"].get<std::string>() + (params.empty() ? "" : ":" + params);
    std::string file = label;
    for (char& c : file)
      if (c == ':' || c == ',' || c == '=') c = '_';
    write_json_file(r, fs::path(a.out) / (file + "-" + std::to_string(r["threads"].get<int>()) + "t.json"));
    const double mk = r["makespan_s"].get<double>();
    std::printf("%-40s %6d %12.3f %12.3f %10.3f %10.3f %9.2f %7llu %7llu %7llu\n", label.c_str(), r["threads"].get<int>(),
                1e3 * mk, 1e3 * r["lower_bound_s"].get<double>(), r["makespan_over_lb"].get<double>(),
                r["efficiency"].get<double>(), mk > 0 ? r["work_s"].get<double>() / mk : 0.0,
                r["splits"].get<unsigned long long>(), r["steals"].get<unsigned long long>(),
                r["shares"].get<unsigned long long>());
    std::fflush(stdout);
  });
  std::printf("wrote %zu run.json files in %s/\n", specs.size() * threads.size(), a.out.c_str());
  return 0;
}

}  // namespace parz::app
