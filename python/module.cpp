// `import parzsweep`: a thin pybind11 layer over the same C++ the CLI runs (apps/). It only
// converts types and releases the GIL around work; every behaviour lives in C++ and is tested
// there. Errors: a bad scene, spec, profile or value raises ValueError, an output that cannot
// be written OSError, each with the CLI's message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <signal.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <functional>
#include <fstream>
#include <optional>

#include "commands.hpp"
#include "parz/analysis/profile.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/threads.hpp"
#include "parz/scheduling/executor.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/output.hpp"
#include "parz/sweep/scene.hpp"
#include "render_job.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;
using nlohmann::json;
using namespace parz;

namespace {

// JSON <-> Python through the json module: exact for the numbers and strings run.json holds.
py::object to_py(const json& j) { return py::module_::import("json").attr("loads")(parz::dump_for_file(j, -1)); }
json from_py(const py::handle& o) {
  return parz::parse_json(py::module_::import("json").attr("dumps")(o).cast<std::string>(), "argument");
}

/// A scene given as a path or a dict, with overrides: the loaded job.
std::unique_ptr<app::RenderJob> load_scene(const py::object& scene, const py::dict& set) {
  json j;
  fs::path base = fs::current_path();
  std::string source = "<dict>";
  if (py::isinstance<py::str>(scene) || py::hasattr(scene, "__fspath__")) {
    source = py::str(scene).cast<std::string>();
    j = app::read_scene_or_volume(source);
    base = fs::absolute(source).parent_path();
  } else if (py::isinstance<py::dict>(scene)) {
    j = from_py(scene);
  } else {
    throw parz::InputError("scene: give a scene file path or a dict");
  }
  for (const auto& [k, v] : set) sweep::apply_override(j, py::str(k).cast<std::string>() + "=" + from_py(v).dump());
  return std::make_unique<app::RenderJob>(j, base, source);
}

sched::TileSpec tiles_of(const std::string& tiles) { return sched::TileSpec::from_text(tiles); }

py::tuple render(const py::object& scene, const std::string& policy, int threads, const std::string& tiles,
                 const py::dict& set, bool check) {
  auto job = load_scene(scene, set);
  app::RenderOptions o;
  o.policy = policy;
  o.threads = threads;
  o.tiles = tiles_of(tiles);
  o.check = check;
  policies::builtin_registry().create(policy.empty() ? policies::builtin_registry().default_policy : policy);
  app::RenderResult res;
  {
    py::gil_scoped_release release;
    res = job->run(o);
  }
  const auto& img = res.image;
  py::array_t<float> arr({img.height, img.width, 4});
  std::memcpy(arr.mutable_data(), img.rgba.data(), img.rgba.size() * sizeof(float));
  return py::make_tuple(arr, to_py(res.report));
}

py::list policies_list() {
  py::list out;
  for (const auto& p : policies::builtin_registry().all()) {
    py::list params;
    for (const auto& s : p.params) {
      py::dict d;
      d["name"] = s.name;
      d["type"] = s.type == sched::ParamType::integer ? "integer"
                  : s.type == sched::ParamType::real  ? "real"
                                                      : "boolean";
      d["default"] = s.default_value;
      d["min"] = s.min;
      d["max"] = s.max;
      d["help"] = s.help;
      params.append(d);
    }
    py::dict d;
    d["name"] = p.name;
    d["description"] = p.description;
    d["parameters"] = params;
    d["granularity"] = p.granularity;
    d["determinism"] = p.determinism;
    d["locking"] = p.locking;
    d["origin"] = p.origin;
    d["default"] = p.name == policies::builtin_registry().default_policy;
    out.append(d);
  }
  return out;
}

py::object profile(const py::object& scene, const py::dict& set, std::vector<int> sizes, int repeat) {
  if (repeat < 1 || repeat > 100) throw parz::UsageError("repeat: " + std::to_string(repeat) + " is not in 1..100");
  auto job = load_scene(scene, set);
  analysis::ProfileOptions o;
  if (!sizes.empty()) o.sizes = sizes;
  o.repeat = repeat;
  json j;
  {
    py::gil_scoped_release release;
    j = job->profile(o).to_json();
  }
  return to_py(j);
}

/// A profile given as a dict or a file path; nullopt when `obj` is something else (a scene).
std::optional<std::pair<analysis::Profile, std::string>> profile_arg(const py::object& obj, json& maybe) {
  std::string source;
  bool is_profile = false;
  if (py::isinstance<py::dict>(obj)) {
    maybe = from_py(obj);
    is_profile = maybe.contains("format");  // Profile::from_json says what is wrong with it
  } else if (py::isinstance<py::str>(obj) || py::hasattr(obj, "__fspath__")) {
    const std::string path = py::str(obj).cast<std::string>();
    maybe = parz::read_json_file(path);
    is_profile = maybe.is_object() && maybe.contains("format");
    source = path;
  }
  if (!is_profile) return std::nullopt;
  analysis::Profile prof = analysis::Profile::from_json(maybe, source.empty() ? std::string("profile") : source);
  if (!prof.source.empty()) source = prof.source;
  return std::make_pair(std::move(prof), source.empty() ? std::string("<dict>") : source);
}

/// While a long call runs without the GIL, Python's own SIGINT handler only notes the signal
/// for later: the KeyboardInterrupt came when the call returned, a minute on. On the main
/// thread (the only one Python sends KeyboardInterrupt to), this scope installs a handler that
/// sets a flag the study polls between cases and within emulated frames, and restores
/// Python's handler afterwards; raise_if_interrupted() then raises KeyboardInterrupt.
class SigintScope {
 public:
  SigintScope() {
    flag().store(false);
    const auto threading = py::module_::import("threading");
    active_ = threading.attr("current_thread")().is(threading.attr("main_thread")());
    if (!active_) return;
    struct sigaction sa {};
    sa.sa_handler = [](int) { flag().store(true); };
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGINT, &sa, &old_);
  }
  ~SigintScope() { restore(); }
  SigintScope(const SigintScope&) = delete;
  SigintScope& operator=(const SigintScope&) = delete;
  const std::atomic<bool>* cancel() const { return active_ ? &flag() : nullptr; }
  void restore() {
    if (active_) ::sigaction(SIGINT, &old_, nullptr);
    active_ = false;
  }
  /// With the GIL held: KeyboardInterrupt if SIGINT came during the scope.
  void raise_if_interrupted() {
    restore();
    if (flag().load()) {
      PyErr_SetNone(PyExc_KeyboardInterrupt);
      throw py::error_already_set();
    }
  }

 private:
  static std::atomic<bool>& flag() {
    static std::atomic<bool> f{false};
    return f;
  }
  bool active_ = false;
  struct sigaction old_ {};
};

/// `threads` as the CLI takes it: one count or a list of counts (TypeError naming the argument).
std::vector<int> thread_counts(const py::object& threads) {
  if (py::isinstance<py::bool_>(threads))
    throw py::type_error("threads: give a worker count or a list of them, not a bool");
  if (py::isinstance<py::int_>(threads)) return {threads.cast<int>()};
  std::vector<int> out;
  if (py::isinstance<py::str>(threads) || !py::hasattr(threads, "__iter__"))
    throw py::type_error("threads: give a worker count or a list of them, not " +
                         py::str(py::type::of(threads).attr("__name__")).cast<std::string>());
  for (const auto& t : threads) {
    if (!py::isinstance<py::int_>(t) || py::isinstance<py::bool_>(t))
      throw py::type_error("threads: every item must be an int, not " +
                           py::str(py::type::of(t).attr("__name__")).cast<std::string>());
    out.push_back(t.cast<int>());
  }
  return out;
}

/// A policy given as a spec string or, as in a sweep spec, {"policy": NAME, "params": {k: v}}.
std::string policy_spec_of(const py::handle& p) {
  if (py::isinstance<py::str>(p)) return p.cast<std::string>();
  if (!py::isinstance<py::dict>(p))
    throw py::type_error("policies: every item must be a spec string or {\"policy\": name, \"params\": {...}}, not " +
                         py::str(py::type::of(p).attr("__name__")).cast<std::string>());
  const json j = from_py(py::reinterpret_borrow<py::object>(p));
  for (const auto& [k, v] : j.items()) {
    (void)v;
    if (k != "policy" && k != "params")
      throw parz::InputError("policies: unknown key '" + k + "' (valid: policy, params)");
  }
  if (!j.contains("policy") || !j["policy"].is_string())
    throw parz::InputError("policies: a dict needs \"policy\": a name");
  std::string spec = j["policy"].get<std::string>(), params;
  if (j.contains("params")) {
    if (!j["params"].is_object()) throw parz::InputError("policies: \"params\" must be a dict {name: value}");
    for (const auto& [k, v] : j["params"].items()) {
      if (!v.is_number() && !v.is_boolean()) throw parz::InputError("policies: params." + k + " must be a number");
      char b[40];
      std::snprintf(b, sizeof b, "%.17g", v.is_boolean() ? (v.get<bool>() ? 1.0 : 0.0) : v.get<double>());
      params += (params.empty() ? "" : ",") + k + "=" + b;
    }
  }
  return params.empty() ? spec : spec + ":" + params;
}

py::object simulate(const py::object& scene_or_profile, const py::object& policies, const py::object& threads_arg,
                    const std::string& tiles, std::uint64_t seed, bool emulate, double scale, const py::dict& set,
                    int frames, double jitter, int runs, bool accept_model_error, const std::string& synchronisation,
                    double task_cost_us) {
  const analysis::SyncCharge sync = analysis::parse_sync_charge(synchronisation);
  if (runs < 1 || runs > 1000) throw parz::UsageError("runs: " + std::to_string(runs) + " is not in 1..1000");
  if (!(jitter >= 0 && jitter < 1)) throw parz::UsageError("jitter: " + std::to_string(jitter) + " is not in [0, 1)");
  if (frames < 1 || frames > 1000) throw parz::UsageError("frames: " + std::to_string(frames) + " is not in 1..1000");
  std::vector<analysis::Profile> sequence;
  std::string source;
  json maybe;
  if (py::isinstance<py::array>(scene_or_profile)) {
    // a per-pixel cost image (seconds, height x width): any renderer's timing image
    const auto costs = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(scene_or_profile);
    if (!costs || costs.ndim() != 2)
      throw parz::InputError("scene_or_profile: a cost image is a 2-D array of seconds per pixel (height x width)");
    if (costs.shape(0) > 1 << 16 || costs.shape(1) > 1 << 16)
      throw parz::InputError("scene_or_profile: a cost image of at most 65536 pixels a side");
    const int h = static_cast<int>(costs.shape(0)), w = static_cast<int>(costs.shape(1));
    sequence.push_back(analysis::profile_from_costs(
        w, h, std::span<const double>(costs.data(), static_cast<std::size_t>(costs.size())),
        task_cost_us >= 0 ? 1e-6 * task_cost_us : analysis::measure_task_overhead(),
        "scene_or_profile (a cost image)"));
    source = "<cost image>";
  } else if (py::isinstance<py::list>(scene_or_profile) || py::isinstance<py::tuple>(scene_or_profile)) {
    // a sequence of frames (a camera orbit): one profile each, the same image size
    std::vector<std::string> names;
    for (const auto& item : scene_or_profile) {
      names.push_back("scene_or_profile[" + std::to_string(names.size()) + "]");
      auto p = profile_arg(py::reinterpret_borrow<py::object>(item), maybe);
      if (!p) throw parz::InputError(names.back() + ": a sequence holds profiles (dicts or files)");
      if (sequence.empty()) source = p->second;
      sequence.push_back(std::move(p->first));
    }
    if (sequence.empty()) throw parz::InputError("scene_or_profile: an empty sequence");
    source = app::check_sequence(sequence, names, source);
  } else if (auto p = profile_arg(scene_or_profile, maybe)) {
    sequence.push_back(std::move(p->first));
    source = p->second;
  } else {
    source = "<dict>";
    if (py::isinstance<py::str>(scene_or_profile) || py::hasattr(scene_or_profile, "__fspath__"))
      source = py::str(scene_or_profile).cast<std::string>();
    auto job = load_scene(scene_or_profile, set);
    py::gil_scoped_release release;  // no Python API from here to the end of the block
    sequence.push_back(job->profile({}));
  }
  for (const auto& p : sequence) app::check_model_trust(p, source, accept_model_error);
  const std::vector<int> threads = thread_counts(threads_arg);
  std::vector<std::string> specs;
  if (py::isinstance<py::str>(policies)) specs = app::parse_policy_list(policies.cast<std::string>());
  else
    for (const auto& p : policies) {
      const std::string s = policy_spec_of(p);
      policies::builtin_registry().create(s);
      specs.push_back(s);
    }
  for (int p : threads)
    if (p < 1 || p > sched::Executor::kMaxThreads)
      throw parz::UsageError("threads: " + std::to_string(p) + " is not in 1..1024");
  std::vector<json> records, summaries;
  SigintScope sigint;
  try {
    py::gil_scoped_release release;
    const app::RunSettings settings{.emulate = emulate,
                                    .scale = scale,
                                    .seed = seed,
                                    .laps = frames,
                                    .jitter = jitter,
                                    .cancel = sigint.cancel(),
                                    .sync = sync,
                                    .runs = runs};
    records = app::simulate_runs(sequence, source, specs, threads, tiles_of(tiles), settings, {},
                                 sequence.size() > 1
                                     ? std::function<void(const json&)>([&](const json& f) { summaries.push_back(f); })
                                     : std::function<void(const json&)>());
  } catch (const analysis::Cancelled&) {
    // raised below, with the GIL
  }
  sigint.raise_if_interrupted();
  // each case's per-frame summaries (the last lap) under "sequence", in frame order
  const std::size_t per_case = sequence.size();
  py::list out;
  for (std::size_t c = 0; c < records.size(); ++c) {
    if (!summaries.empty()) {
      json seq = json::array();
      for (std::size_t f = 0; f < per_case; ++f) seq.push_back(summaries[c * per_case + f]);
      records[c]["sequence"] = std::move(seq);
    }
    out.append(to_py(records[c]));
  }
  return out;
}

py::object sweep_run(const py::object& spec, const std::string& out_dir, bool resume) {
  app::SweepArgs a;
  a.out = out_dir;
  a.resume = resume;
  if (py::isinstance<py::dict>(spec)) {
    fs::create_directories(out_dir);
    a.spec = (fs::path(out_dir) / "spec.json").string();  // scene paths in a dict are relative to the cwd
    json j = from_py(spec);
    if (j.contains("scenes") && j["scenes"].is_array())
      for (auto& s : j["scenes"]) {
        auto fix = [](json& f) {
          if (f.is_string() && fs::path(f.get<std::string>()).is_relative())
            f = fs::absolute(f.get<std::string>()).string();
        };
        if (s.is_object() && s.contains("file")) fix(s["file"]);
        else fix(s);
      }
    parz::write_file_atomically(a.spec, parz::dump_for_file(j) + "\n");
  } else if (py::isinstance<py::str>(spec) || py::hasattr(spec, "__fspath__")) {
    a.spec = py::str(spec).cast<std::string>();
  } else {
    throw py::type_error("spec: give a sweep spec file path or a dict, not " +
                         py::str(py::type::of(spec).attr("__name__")).cast<std::string>());
  }
  int code;
  {
    py::gil_scoped_release release;
    code = app::cmd_sweep(a);
  }
  if (code == 130) {  // SIGINT stopped it after a run; the CLI's resume line has been printed
    PyErr_SetString(PyExc_KeyboardInterrupt,
                    ("sweep interrupted; resume with parzsweep.sweep(spec, '" + out_dir + "', resume=True)").c_str());
    throw py::error_already_set();
  }
  py::list out;
  std::ifstream in(fs::path(out_dir) / "results.jsonl");
  for (std::string line; std::getline(in, line);) out.append(to_py(parz::parse_json(line, "results.jsonl")));
  return out;
}

py::object report(const py::object& runs, const py::object& out, const py::object& trace,
                  const std::vector<std::string>& gantt, int max_gantt, const std::string& title,
                  const py::object& image) {
  auto path_of = [](const py::object& o) { return py::str(o).cast<std::string>(); };
  auto is_path = [](const py::object& o) { return py::isinstance<py::str>(o) || py::hasattr(o, "__fspath__"); };
  if (max_gantt < 0 || max_gantt > 100000)
    throw parz::UsageError("max_gantt: " + std::to_string(max_gantt) + " is not in 0..100000");
  std::vector<json> records;  // in the order given: a path's records (a directory's sorted), a dict as it is
  if (is_path(runs)) {
    records = app::read_runs({path_of(runs)});
  } else if (py::isinstance<py::list>(runs) || py::isinstance<py::tuple>(runs)) {
    std::size_t i = 0;
    for (const auto& item : runs) {
      const auto o = py::reinterpret_borrow<py::object>(item);
      if (is_path(o)) {
        for (auto& r : app::read_runs({path_of(o)})) records.push_back(std::move(r));
      } else if (py::isinstance<py::dict>(o)) {
        records.push_back(from_py(o));
      } else {
        throw parz::UsageError("runs[" + std::to_string(i) + "]: a run.json path or a run dict");
      }
      ++i;
    }
  } else {
    throw parz::UsageError("runs: a run.json file or directory (a sweep's too), or a list of paths or run dicts");
  }
  app::ReportArgs a;
  if (!out.is_none()) a.out = path_of(out);
  if (!trace.is_none()) a.trace = path_of(trace);
  if (!image.is_none()) a.image = path_of(image);
  a.title = title;
  a.gantt = gantt;
  a.max_gantt = max_gantt;
  if (!a.out.empty() || !a.trace.empty()) app::write_report(records, a);
  if (!out.is_none()) return py::none();
  return py::str(analysis::html_report(records, app::report_options(a)));  // the page itself
}

py::array_t<float> read_image(const std::string& path) {
  const auto img = sweep::read_image(path);
  py::array_t<float> arr({img.height, img.width, 4});
  std::memcpy(arr.mutable_data(), img.rgba.data(), img.rgba.size() * sizeof(float));
  return arr;
}

}  // namespace

PYBIND11_MODULE(_parzsweep, m) {
  m.doc() = "parzsweep: RZSweep volume rendering under pluggable tile-scheduling policies, their simulation and sweeps";
  m.attr("__version__") = PARZ_VERSION;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const py::error_already_set&) {  // Python's own, and pybind11's: theirs to translate
      throw;
    } catch (const py::builtin_exception&) {
      throw;
    } catch (const std::bad_alloc&) {  // MemoryError
      throw;
    } catch (const sched::ThreadLimitError& e) {  // the system would not start the threads asked for
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const std::exception& e) {
      // parz::classify_error, the CLI's table: bad input or usage is a ValueError, an output
      // that could not be written (or a directory that could not be made) an OSError, and a
      // bug a RuntimeError that says so
      switch (parz::classify_error(e).kind) {
        case parz::ErrorKind::input:
        case parz::ErrorKind::usage: PyErr_SetString(PyExc_ValueError, e.what()); break;
        case parz::ErrorKind::output: PyErr_SetString(PyExc_OSError, e.what()); break;
        case parz::ErrorKind::internal:
          PyErr_SetString(PyExc_RuntimeError, (std::string("internal error: ") + e.what()).c_str());
          break;
      }
    }
  });
  // the CLI's defaults (apps/defaults.hpp), also readable as parzsweep.defaults
  const auto& reg = policies::builtin_registry();
  py::dict defaults;
  defaults["policy"] = reg.default_policy;
  defaults["render_threads"] = app::defaults::render_threads();
  defaults["tiles"] = app::defaults::kTiles;
  defaults["simulate_threads"] = app::parse_thread_list(app::defaults::kSimulateThreads);
  defaults["simulate_policies"] = app::defaults::kSimulatePolicies;
  m.attr("defaults") = defaults;
  m.def("render", &render, py::arg("scene"), py::arg("policy") = reg.default_policy,
        py::arg("threads") = app::defaults::render_threads(), py::arg("tiles") = app::defaults::kTiles,
        py::arg("set") = py::dict(), py::arg("check") = true,
        "Render a scene (path or dict) under a policy; returns (image float32 HxWx4 premultiplied RGBA, run dict). "
        "The defaults are the CLI's (parzsweep.defaults).");
  m.def("policies", &policies_list, "Every registered policy: name, description, parameters, notes.");
  m.def("profile", &profile, py::arg("scene"), py::arg("set") = py::dict(), py::arg("sizes") = std::vector<int>{},
        py::arg("repeat") = 2, "Measure a scene's cost profile on one thread; returns the profile dict.");
  m.def("simulate", &simulate, py::arg("scene_or_profile"),
        py::arg("policies") = py::str(app::defaults::kSimulatePolicies),
        py::arg("threads") = py::cast(app::parse_thread_list(app::defaults::kSimulateThreads)),
        py::arg("tiles") = app::defaults::kTiles, py::arg("seed") = 1, py::arg("emulate") = false,
        py::arg("scale") = 20.0, py::arg("set") = py::dict(), py::arg("frames") = 1, py::arg("jitter") = 0.0,
        py::arg("runs") = 1, py::arg("accept_model_error") = false, py::arg("synchronisation") = "machine",
        py::arg("task_cost_us") = -1.0,
        "Simulate policies at many worker counts on a profile (dict or file), a scene, a per-pixel cost image (a 2-D "
        "array of seconds, each task costing task_cost_us more; default: the framework's measured overhead), or a list "
        "of profiles (a "
        "sequence of frames, e.g. a camera orbit, played `frames` times on one policy object per case; each run "
        "dict then holds the last lap's per-frame summaries under 'sequence'); jitter (simulated only) is the "
        "relative noise on each band's price, runs > 1 runs each case at seeds seed.. and returns the median run "
        "with every run's makespan under 'runs_makespan_s'; synchronisation ('machine', 'oversubscribed' or 'off', "
        "as the CLI's --synchronisation) is how the executor's start and wake-up costs are charged; a profile whose "
        "model misses its held-out goal raises "
        "ValueError unless accept_model_error=True; returns run dicts.");
  m.def("sweep", &sweep_run, py::arg("spec"), py::arg("out_dir"), py::arg("resume") = false,
        "Run a sweep spec (path or dict) into out_dir; returns the results.jsonl records.");
  m.def("report", &report, py::arg("runs"), py::arg("out") = py::none(), py::arg("trace") = py::none(),
        py::arg("gantt") = std::vector<std::string>{}, py::arg("max_gantt") = 24,
        py::arg("title") = "parzsweep load-balance report", py::arg("image") = py::none(),
        "The HTML report of runs (a run.json file, a directory of them or a sweep's output directory, or a list "
        "of paths or run dicts such as simulate returns), as `parzsweep report` writes it: to `out`, or returned as "
        "a string when out is None; `trace` also writes the Chrome trace of the runs `gantt` selects "
        "('policy=job-sharing,P=64', as the CLI's --gantt).");
  m.def("read_image", &read_image, py::arg("path"), "Read an image (EXR, PNG, ...) as float32 HxWx4.");
}
