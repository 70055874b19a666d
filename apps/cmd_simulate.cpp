// `parzsweep simulate`: the registry's policies at many worker counts, in virtual time on a
// cost profile (or, with --emulate, on the real executor with a renderer that sleeps for the
// profile's costs). One run.json per case in --out, a summary table on stdout.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <filesystem>
#include <fstream>
#include <span>
#include <stdexcept>

#include "commands.hpp"
#include "parz/analysis/common_bound.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/profile.hpp"
#include "parz/analysis/rank_sim.hpp"
#include "parz/distributed/strategy.hpp"
#include "parz/analysis/report.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "parz/base/error.hpp"
#include "cost_image.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/output.hpp"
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

std::vector<int> parse_thread_list(const std::string& text, const std::string& option) {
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
      throw UsageError(option + ": '" + item + "' is not a count in 1..1024");
    out.push_back(v);
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return out;
}

analysis::Profile read_profile(const std::string& path) {
  return analysis::Profile::from_json(parz::read_json_file(path), path);
}

void check_model_trust(const analysis::Profile& profile, const std::string& name, bool accept) {
  const std::string warning = profile.model_warning();
  if (warning.empty()) return;
  const char* env = std::getenv("PARZSWEEP_ACCEPT_MODEL_ERROR");
  if (accept || (env && std::string(env) == "1")) {
    std::fprintf(
        stderr,
        "parzsweep: warning: %s: %s Simulating on it anyway (model error accepted); its results carry that error.\n",
        name.c_str(), warning.c_str());
    return;
  }
  throw parz::InputError(name + ": " + warning +
                         " Measure the profile again on an idle core (taskset -c 0, --repeat 5), or accept the "
                         "error: simulate --accept-model-error, a sweep spec's \"accept_model_error\": true, Python "
                         "simulate(..., accept_model_error=True)");
}

json simulated_run(const sched::Trace& trace, const sched::Policy& policy, const std::string& mode,
                   const std::string& source, const analysis::Profile& profile, const sched::TileSpec& tiles,
                   std::size_t tile_count, analysis::SyncCharge sync) {
  json r = analysis::run_record(trace, policy, {mode, source, profile.width, profile.height, tiles, tile_count});
  // how far the numbers can be trusted: the model's fit on its calibration rects, its error
  // on tilings it was not fitted on (profile --validate), and the synchronisation charged
  json held_out = nullptr;
  if (profile.held_out.measured)
    held_out = {{"tilings", profile.held_out.tilings},
                {"worst_median_rel_err", profile.held_out.worst_median_rel},
                {"worst_p90_rel_err", profile.held_out.worst_p90_rel},
                {"warning", profile.held_out.warning}};
  json probes = nullptr;  // the chosen model's error on the profile's held-out probes
  if (const auto* c = profile.chosen()) {
    probes = json::array();
    for (const auto& g : c->groups)
      probes.push_back(
          {{"group", g.name}, {"tasks", g.tasks}, {"median_rel_err", g.median_rel}, {"p90_rel_err", g.p90_rel}});
  }
  r["model"] = {{"profile", profile.source},
                {"kind", analysis::model_name(profile.kind)},
                {"margin_px", profile.margin},
                {"probes", probes},
                {"probe_score", profile.chosen() ? json(profile.chosen()->score) : json(nullptr)},
                {"fit_median_rel_err", profile.fit.median_rel},
                {"fit_p90_rel_err", profile.fit.p90_rel},
                {"held_out", held_out},
                {"synchronisation", nullptr}};
  if (mode == "emulated") {  // the real executor pays its own
    r["model"]["synchronisation"] = {{"charge", "the real executor's"}};
  } else if (profile.sync.measured() && sync != analysis::SyncCharge::off) {
    json s = profile.sync.to_json();
    s["charge"] = analysis::sync_charge_name(sync);
    s["charged_threads"] = profile.sync.charged_threads(trace.threads, sync);
    r["model"]["synchronisation"] = std::move(s);
  }
  return r;
}

std::string check_sequence(std::span<const analysis::Profile> sequence, const std::vector<std::string>& names,
                           const std::string& first_source) {
  for (std::size_t i = 1; i < sequence.size(); ++i)
    if (sequence[i].width != sequence[0].width || sequence[i].height != sequence[0].height)
      throw parz::InputError(names[i] + ": image is " + std::to_string(sequence[i].width) + "x" +
                             std::to_string(sequence[i].height) + ", the sequence's first profile " +
                             std::to_string(sequence[0].width) + "x" + std::to_string(sequence[0].height));
  return sequence.size() > 1 ? first_source + " (+" + std::to_string(sequence.size() - 1) + " more frames)"
                             : first_source;
}

std::vector<json> simulate_runs(std::span<const analysis::Profile> sequence, const std::string& source,
                                const std::vector<std::string>& specs, const std::vector<int>& threads,
                                const sched::TileSpec& tile_spec, const RunSettings& set,
                                const std::function<void(const json&)>& each,
                                const std::function<void(const json&)>& each_frame) {
  if (sequence.empty()) throw UsageError("simulate: no profile");
  if (set.runs < 1) throw UsageError("simulate: runs must be at least 1");
  if (set.runs > 1 && sequence.size() > 1)
    throw UsageError("simulate: several runs per case take one profile, not a sequence of frames");
  if (set.emulate && set.jitter != 0)
    throw UsageError("simulate: jitter is the simulator's noise; an emulation has the host's own");
  const auto tiles = sched::make_fitting_tiles(sequence[0].width, sequence[0].height, tile_spec);
  // what the tiles cost as one task each, per frame: no schedule of these tiles does less work
  std::vector<double> tiles_work(sequence.size(), 0.0);
  for (std::size_t i = 0; i < sequence.size(); ++i)
    for (const auto& t : tiles) tiles_work[i] += sequence[i].predict_s(t);
  const auto& reg = policies::builtin_registry();
  // the common bound of the recorded (last) frame's tiling: every policy's run is set against it
  const auto bound = analysis::common_bound(sequence.back(), tiles, 1);
  const int laps = std::max(set.laps, 1);
  const char* mode = set.emulate ? "emulated" : "simulated";
  std::vector<json> out;
  for (const auto& spec : specs)
    for (int p : threads) {
      std::vector<json> tries;
      for (int run = 0; run < set.runs; ++run) {
        const std::uint64_t seed = set.seed + static_cast<std::uint64_t>(run);
        auto policy = reg.create(spec);  // one object for all frames: policies may learn from the last
        sched::Trace trace;
        for (int lap = 0; lap < laps; ++lap)
          for (std::size_t i = 0; i < sequence.size(); ++i) {
            if (set.cancel && set.cancel->load()) throw analysis::Cancelled();  // between frames and cases
            if (set.emulate) {
              trace = analysis::emulate(*policy, sequence[i], tiles, p, set.scale, set.cancel);
            } else {
              analysis::SimOptions o;
              o.seed = seed;
              o.jitter = set.jitter;
              o.synchronisation = set.sync;
              trace = analysis::simulate(*policy, sequence[i], tiles, p, o);
            }
            if (each_frame && lap + 1 == laps) {
              const auto m = analysis::frame_metrics(trace);
              const double bound = tiles_work[i] / p;
              each_frame({{"frame", i},
                          {"scene", sequence[i].source},
                          {"policy", policy->name()},
                          {"params", policy->params()},
                          {"threads", p},
                          {"tiles", tile_spec.str()},
                          {"makespan_s", m.makespan_s},
                          {"lower_bound_s", m.lower_bound_s},
                          {"work_s", m.work_s},
                          {"tiles_work_s", tiles_work[i]},
                          {"bound_s", bound},
                          {"makespan_over_bound", bound > 0 ? m.makespan_s / bound : 0.0},
                          {"splits", m.splits},
                          {"steals", m.steals},
                          {"shares", m.shares},
                          {"mode", mode},
                          {"setup_host_s", trace.setup_host_s},
                          {"teardown_host_s", trace.teardown_host_s}});
            }
          }
        json r = simulated_run(trace, *policy, mode, source, sequence.back(), tile_spec, tiles.size(), set.sync);
        analysis::add_common_bound(r, analysis::at_threads(bound, p));
        const int frames = laps * static_cast<int>(sequence.size());
        if (frames > 1) r["frames"] = frames;  // the record is the last frame's
        r["seed"] = seed;
        if (set.emulate) r["scale"] = set.scale;
        if (set.jitter != 0) r["jitter"] = set.jitter;
        tries.push_back(std::move(r));
      }
      json r;
      if (tries.size() == 1) {
        r = std::move(tries[0]);
      } else {  // the median run (the lower middle if even; ties by run), every run's makespan beside it
        std::vector<std::pair<double, std::size_t>> by_makespan;
        json all = json::array();
        for (std::size_t i = 0; i < tries.size(); ++i) {
          by_makespan.emplace_back(tries[i]["makespan_s"].get<double>(), i);
          all.push_back(by_makespan.back().first);
        }
        std::sort(by_makespan.begin(), by_makespan.end());
        r = std::move(tries[by_makespan[(by_makespan.size() - 1) / 2].second]);
        r["runs_makespan_s"] = std::move(all);
      }
      if (each) each(r);
      out.push_back(std::move(r));
    }
  return out;
}

namespace {

/// --ranks: every strategy x policy x R x T at the rank level (analysis::simulate_ranks).
int simulate_rank_runs(const SimulateArgs& a, const analysis::Profile& profile, const std::string& source,
                       const std::vector<std::string>& specs, const std::vector<int>& threads) {
  const auto ranks = parse_thread_list(a.ranks, "--ranks");
  std::vector<dist::Strategy> strategies;
  for (const auto& d : a.distribute) strategies.push_back(dist::builtin_strategies().resolve(d));
  if (strategies.empty())
    for (const auto& info : dist::builtin_strategies().all())
      strategies.push_back(dist::builtin_strategies().resolve(info.name));
  const auto tiles = sched::make_fitting_tiles(profile.width, profile.height, a.tiles);
  analysis::LatencyModel lat;
  lat.per_message_s = a.latency_us * 1e-6;
  lat.per_byte_s = 1e-9 / a.gbytes_per_s;
  // the plans need cost estimates: the profile's predictions stand in for the renderer's
  std::vector<double> est;
  for (const auto& t : tiles) est.push_back(profile.predict_s(t));
  analysis::SimOptions o;
  o.seed = a.seed;
  o.jitter = a.jitter;
  o.synchronisation = a.synchronisation;
  std::printf("%s: %dx%d, tiles %s (%zu), ranks x threads simulated on the cost profile; messages %g us + %g GB/s\n",
              source.c_str(), profile.width, profile.height, a.tiles.str().c_str(), tiles.size(), a.latency_us,
              a.gbytes_per_s);
  std::printf("%-22s %-24s %5s %4s %12s %12s %9s %9s %10s\n", "strategy", "policy", "R", "T", "makespan ms", "frame ms",
              "speedup", "mksp/LB", "messages");
  double work = 0;
  for (const auto& t : tiles) work += profile.predict_s(t);
  const auto bound = analysis::common_bound(profile, tiles, 1);
  std::size_t n = 0;
  std::vector<std::pair<fs::path, std::string>> outputs;  // written together at the end
  for (const auto& st : strategies)
    for (const auto& spec : specs)
      for (int r : ranks)
        for (int t : threads) {
          const auto plan = st.plan(tiles, est, r);
          const auto res = analysis::simulate_ranks([&] { return policies::builtin_registry().create(spec); }, plan,
                                                    profile, tiles, r, t, lat, o);
          auto policy = policies::builtin_registry().create(spec);
          json j =
              simulated_run(res.trace, *policy, "simulated", source, profile, a.tiles, tiles.size(), a.synchronisation);
          analysis::add_common_bound(j, analysis::at_threads(bound, r * t));
          j["ranks"] = r;
          j["threads_per_rank"] = t;
          j["distribute"] = st.spec();
          j["frame_s"] = res.frame_s;
          json per = json::array();
          for (int k = 0; k < r; ++k) {
            const auto K = static_cast<std::size_t>(k);
            per.push_back({{"rank", k},
                           {"frame_s", res.rank_end_s[K]},
                           {"busy_s", res.rank_busy_s[K]},
                           {"tiles", res.rank_tiles[K]},
                           {"messages_sent", res.rank_messages[K]},
                           {"bytes_sent", res.rank_bytes[K]}});
          }
          j["per_rank"] = per;
          j["messages"] = {{"count", res.messages}, {"bytes", res.bytes}};
          j["latency_model"] = {{"per_message_s", lat.per_message_s}, {"per_byte_s", lat.per_byte_s}};
          std::string file = st.spec() + "-" + spec;
          for (char& c : file)
            if (c == ':' || c == ',' || c == '=') c = '_';
          outputs.emplace_back(fs::path(a.out) / (file + "-" + std::to_string(r) + "r" + std::to_string(t) + "t.json"),
                               parz::dump_for_file(j) + "\n");
          std::printf("%-22s %-24s %5d %4d %12.3f %12.3f %9.2f %9.3f %10llu\n", st.spec().c_str(), spec.c_str(), r, t,
                      1e3 * res.makespan_s, 1e3 * res.frame_s, res.makespan_s > 0 ? work / res.makespan_s : 0.0,
                      j["makespan_over_lb"].get<double>(), static_cast<unsigned long long>(res.messages));
          std::fflush(stdout);
          ++n;
        }
  parz::write_files_together(outputs);  // all of them or none, whatever signal comes
  std::printf("wrote %zu run.json file%s in %s\n", n, n == 1 ? "" : "s", fs::path(a.out).string().c_str());
  return 0;
}

}  // namespace

int cmd_simulate(const SimulateArgs& a) {
  const auto specs = parse_policy_list(a.policies);
  const auto threads = parse_thread_list(a.threads);
  if (a.emulate)
    for (int p : threads)
      if (p > analysis::kMaxEmulatedThreads)  // before the profile is measured, not after
        throw InputError("--emulate runs real threads: at most " + std::to_string(analysis::kMaxEmulatedThreads) +
                         ", got " + std::to_string(p));
  if (a.out.empty()) throw parz::OutputError("simulate: give --out DIR for the run.json files");
  std::vector<analysis::Profile> sequence;
  std::string source;
  if (!a.cost_image.empty()) {
    const CostImage img = read_cost_image(a.cost_image);
    sequence.push_back(analysis::profile_from_costs(
        img.width, img.height, img.seconds,
        a.task_cost_us >= 0 ? 1e-6 * a.task_cost_us : analysis::measure_task_overhead(), a.cost_image));
    source = a.cost_image;
  } else if (!a.profiles.empty()) {
    for (const auto& path : a.profiles) {
      sequence.push_back(read_profile(path));
      check_model_trust(sequence.back(), path, a.accept_model_error);
    }
    source = check_sequence(sequence, a.profiles, sequence[0].source.empty() ? a.profiles[0] : sequence[0].source);
  } else {
    json j = read_scene_or_volume(a.scene);
    for (const auto& s : a.sets) sweep::apply_override(j, s);
    const RenderJob job(j, fs::absolute(a.scene).parent_path(), a.scene);
    std::fprintf(stderr, "simulate: profiling %s on one thread first (parzsweep profile --out saves it for reuse)\n",
                 a.scene.c_str());
    sequence.push_back(job.profile({}));
    check_model_trust(sequence.back(), "the profile of " + a.scene, a.accept_model_error);
    source = a.scene;
  }
  const analysis::Profile& profile = sequence[0];
  fs::create_directories(a.out);
  if (!a.ranks.empty()) return simulate_rank_runs(a, profile, source, specs, threads);
  const auto tiles = sched::make_fitting_tiles(profile.width, profile.height, a.tiles);
  const char* mode = a.emulate ? "emulated" : "simulated";
  char scale_note[64] = "";
  if (a.emulate) std::snprintf(scale_note, sizeof scale_note, ", sleeps scaled x%g", a.scale);
  std::printf("%s: %dx%d, tiles %s (%zu), %s on the cost profile%s\n", source.c_str(), profile.width, profile.height,
              a.tiles.str().c_str(), tiles.size(), mode, scale_note);
  if (a.runs > 1 && a.emulate)
    std::printf("each case emulated %d times; the table and run.json give the median run\n", a.runs);
  else if (a.runs > 1)
    std::printf("each case run %d times (seeds %llu..%llu); the table and run.json give the median run\n", a.runs,
                static_cast<unsigned long long>(a.seed), static_cast<unsigned long long>(a.seed + a.runs - 1));
  int width = 6;  // the policy column as wide as its longest label (a long one misaligned the table)
  for (const auto& spec : specs) {
    const auto p = policies::builtin_registry().create(spec);
    width = std::max(width, static_cast<int>(p->name().size() + (p->params().empty() ? 0 : 1 + p->params().size())));
  }
  std::printf("%-*s %6s %12s %12s %10s %10s %-6s %10s %9s %7s %7s %7s%s\n", width, "policy", "P", "makespan ms",
              "LB ms", "mksp/LB", "mksp/CB", "binds", "efficiency", "speedup", "splits", "steals", "shares",
              a.runs > 1 ? "   runs min..max ms" : "");
  // a sequence of profiles (a camera orbit, an animation): one record per frame of the last lap
  std::string frames_out;
  const fs::path frames_path = fs::path(a.out) / "frames.jsonl";
  std::vector<std::pair<fs::path, std::string>> outputs;  // every file, written together at the end
  if (sequence.size() > 1) {
    std::printf(
        "%zu frames in sequence, played %d time%s on one policy object per case; every frame of the last in %s\n",
        sequence.size(), a.frames, a.frames > 1 ? "s" : "", frames_path.string().c_str());
  }
  auto each_frame = [&](json f) {
    f["profile"] = a.profiles[f["frame"].get<std::size_t>()];
    frames_out += parz::dump_for_file(f, -1) + "\n";
  };
  const RunSettings settings{.emulate = a.emulate,
                             .scale = a.scale,
                             .seed = a.seed,
                             .laps = a.frames,
                             .jitter = a.jitter,
                             .cancel = nullptr,
                             .sync = a.synchronisation,
                             .runs = a.runs};
  simulate_runs(
      sequence, source, specs, threads, a.tiles, settings,
      [&](const json& r) {
        const std::string params = r["params"].get<std::string>();
        const std::string label = r["policy"].get<std::string>() + (params.empty() ? "" : ":" + params);
        std::string file = label;
        for (char& c : file)
          if (c == ':' || c == ',' || c == '=') c = '_';
        outputs.emplace_back(fs::path(a.out) / (file + "-" + std::to_string(r["threads"].get<int>()) + "t.json"),
                             parz::dump_for_file(r) + "\n");
        const double mk = r["makespan_s"].get<double>();
        std::string range;
        if (r.contains("runs_makespan_s")) {
          double lo = mk, hi = mk;
          for (const auto& v : r["runs_makespan_s"])
            lo = std::min(lo, v.get<double>()), hi = std::max(hi, v.get<double>());
          char buf[64];
          std::snprintf(buf, sizeof buf, "   %.3f..%.3f", 1e3 * lo, 1e3 * hi);
          range = buf;
        }
        std::printf("%-*s %6d %12.3f %12.3f %10.3f %10.3f %-6s %10.3f %9.2f %7llu %7llu %7llu%s\n", width,
                    label.c_str(), r["threads"].get<int>(), 1e3 * mk, 1e3 * r["lower_bound_s"].get<double>(),
                    r["makespan_over_lb"].get<double>(), r["makespan_over_common_bound"].get<double>(),
                    r["bound_binds"].get<std::string>() == "work/P" ? "work" : "unit", r["efficiency"].get<double>(),
                    mk > 0 ? r["work_s"].get<double>() / mk : 0.0, r["splits"].get<unsigned long long>(),
                    r["steals"].get<unsigned long long>(), r["shares"].get<unsigned long long>(), range.c_str());
        std::fflush(stdout);
      },
      sequence.size() > 1 ? std::function<void(const json&)>(each_frame) : std::function<void(const json&)>());
  if (sequence.size() > 1) outputs.emplace_back(frames_path, std::move(frames_out));
  parz::write_files_together(outputs);  // an interrupted simulate leaves none of its files
  std::printf("wrote %zu run.json files in %s\n", specs.size() * threads.size(), fs::path(a.out).string().c_str());
  return 0;
}

}  // namespace parz::app
