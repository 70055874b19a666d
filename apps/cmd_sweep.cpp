// `parzsweep sweep SPEC.json --out DIR [--resume] [--dry-run]`: runs a sweep spec (sweep.hpp)
// in real, simulated or emulated mode. Each scene is loaded and classified once (and profiled
// once for the simulated modes). Every run appends one line to DIR/results.jsonl as it ends;
// SIGINT or SIGTERM stops after the current run and says how to resume.
#include <fcntl.h>
#include <sys/file.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "parz/analysis/common_bound.hpp"
#include "parz/analysis/html_report.hpp"
#include "parz/analysis/metrics.hpp"
#include "parz/analysis/report.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/sweep/scene.hpp"
#include "render_job.hpp"
#include "sweep.hpp"

namespace parz::app {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

volatile sig_atomic_t g_stop = 0;
extern "C" void on_stop_signal(int) { g_stop = 1; }

std::string clock_text(double s) {
  const long t = std::lround(std::max(0.0, s));
  char b[32];
  std::snprintf(b, sizeof b, "%02ld:%02ld", t / 60, t % 60);
  return b;
}

/// One line per run on a terminal (a bar redrawn in place), plain lines otherwise.
class Progress {
 public:
  Progress(std::size_t total, std::size_t skipped)
      : total_(total), done_(skipped), skipped_(skipped), tty_(::isatty(2)) {}
  void step(const std::string& what) {
    ++done_;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    const std::size_t ran = done_ - skipped_;
    const double eta = ran ? el / double(ran) * double(total_ - done_) : 0;
    if (tty_) {
      const int width = 30, fill = total_ ? static_cast<int>(width * done_ / total_) : width;
      std::fprintf(stderr, "\r[%s%s] %zu/%zu runs, %s elapsed, ETA %s  %-40.40s", std::string(fill, '#').c_str(),
                   std::string(width - fill, '.').c_str(), done_, total_, clock_text(el).c_str(),
                   clock_text(eta).c_str(), what.c_str());
      if (done_ == total_) std::fprintf(stderr, "\n");
    } else {
      std::fprintf(stderr, "sweep: %zu/%zu runs done (%s), %.1f s elapsed, ETA %.1f s\n", done_, total_, what.c_str(),
                   el, eta);
    }
  }
  void finish_line() {
    if (tty_ && done_ != total_) std::fprintf(stderr, "\n");
  }

 private:
  std::size_t total_, done_, skipped_;
  bool tty_;
  std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

/// results.jsonl: the recorded lines. Only a torn last line (no newline: a write cut by
/// SIGKILL or a full disk) is dropped, and cut from the file when `cut_torn`; any other bad
/// line is refused with its number, and nothing is changed. A symlink is refused.
std::vector<json> load_results(const fs::path& path, bool cut_torn) {
  std::vector<json> out;
  std::error_code ec;
  const auto st = fs::symlink_status(path, ec);
  if (ec || st.type() == fs::file_type::not_found) return out;
  if (st.type() == fs::file_type::symlink)
    throw parz::InputError(path.string() +
                           ": is a symbolic link; a sweep writes its own results.jsonl and never through a link");
  const std::string text = parz::read_regular_file(path, "results.jsonl", parz::kMaxJsonBytes);
  std::size_t pos = 0;
  out = parse_results(text, path.string(), pos);
  if (pos < text.size()) {
    std::fprintf(
        stderr,
        "sweep: %s: dropped the torn last line at byte %zu (%zu bytes without a newline: an interrupted write)\n",
        path.string().c_str(), pos, text.size() - pos);
    if (cut_torn) {
      const int fd = ::open(path.c_str(), O_WRONLY | O_NOFOLLOW | O_CLOEXEC);
      if (fd < 0 || ::ftruncate(fd, static_cast<off_t>(pos)) != 0) {
        if (fd >= 0) ::close(fd);
        throw parz::OutputError(path.string() + ": cannot cut the torn line");
      }
      ::close(fd);
    }
  }
  return out;
}

/// The output directory, held by one sweep at a time (flock on DIR/.sweep.lock, which holds
/// the owner's pid). The lock ends with the process, however it ends.
class DirLock {
 public:
  explicit DirLock(const fs::path& dir) {
    const fs::path p = dir / ".sweep.lock";
    fd_ = ::open(p.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd_ < 0) throw parz::OutputError(p.string() + ": cannot open the lock file: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      char buf[32] = {};
      const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
      ::close(fd_);
      const std::string pid = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "?";
      throw parz::OutputError(dir.string() + ": another sweep (pid " + parz::short_text(pid.substr(0, pid.find('\n'))) +
                              ") is writing this directory; wait for it to end, or give another --out");
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
      // the lock holds without the pid; a second sweep's message then says "pid ?"
    }
  }
  ~DirLock() { ::close(fd_); }
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

 private:
  int fd_ = -1;
};

/// `s` as one shell word (single quotes when it needs any).
std::string shell_word(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./=:,+@%") ==
                        std::string::npos)
    return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string csv_field(const json& v) {
  std::string s = v.is_string() ? v.get<std::string>() : v.is_null() ? "" : v.dump();
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

json result_line(const SweepRun& run, const json& r) {
  json line = run.config();
  line["key"] = run.key();
  for (const char* k : kResultMetrics) line[k] = r.at(k);
  line["counters"] = r.at("counters");
  for (const char* k :
       {"tiling_work_s", "common_bound_s", "bound_binds", "makespan_over_common_bound", "redundant_work_s"})
    if (r.contains(k)) line[k] = r[k];  // the common bound (a real run without its error check has none)
  line["tile_count"] = r.value("tile_count", 0);
  if (r.contains("error")) line["identical"] = r["error"]["identical"];
  return line;
}

struct SceneState {
  std::unique_ptr<RenderJob> job;
  std::unique_ptr<analysis::Profile> profile;
};

}  // namespace

int cmd_sweep(const SweepArgs& a) {
  const json spec_json = parz::read_json_file(a.spec);
  SweepSpec spec;
  try {
    spec = parse_sweep_spec(spec_json, fs::absolute(a.spec).parent_path());
  } catch (const parz::InputError& e) {
    throw parz::InputError(a.spec + ": " + e.what());
  }
  const std::size_t total = spec.runs.size();
  std::vector<SceneState> scenes(spec.scenes);
  auto scene_job = [&](const SweepRun& run) -> const RenderJob& {
    auto& st = scenes[run.scene_index];
    if (!st.job) {
      const std::string entry = "scenes[" + std::to_string(run.scene_index) + "]";
      try {
        json j = read_scene_or_volume(run.scene_path);
        for (const auto& [k, v] : run.set.items()) sweep::apply_override(j, k + "=" + v.dump(), entry + ".set");
        st.job = std::make_unique<RenderJob>(j, run.scene_path.parent_path(), run.scene);
      } catch (const parz::InputError& e) {
        throw parz::InputError(a.spec + ": " + entry + ": " + e.what());
      }
    }
    return *st.job;
  };
  // A simulated scene's profile: the spec's, checked against the scene's image, or measured
  // once and kept in DIR/profiles/ (to read what the runs were priced by, or to reuse)
  auto scene_profile = [&](const SweepRun& run, const RenderJob& job) {
    const std::string entry = a.spec + ": scenes[" + std::to_string(run.scene_index) + "].profile";
    if (!run.profile_path.empty()) {
      auto p = std::make_unique<analysis::Profile>(read_profile(run.profile_path.string()));
      check_model_trust(*p, entry, spec.accept_model_error);
      if (p->width != job.scene().width || p->height != job.scene().height)
        throw parz::InputError(entry + ": the profile is of a " + std::to_string(p->width) + "x" +
                               std::to_string(p->height) + " image, the scene renders " +
                               std::to_string(job.scene().width) + "x" + std::to_string(job.scene().height));
      return p;
    }
    auto p = std::make_unique<analysis::Profile>(job.profile({}));
    fs::create_directories(fs::path(a.out) / "profiles");
    const fs::path saved = fs::path(a.out) / "profiles" / ("scene-" + std::to_string(run.scene_index) + ".json");
    write_json_file(p->to_json(), saved);  // kept either way: the measurement, to look at or reuse
    check_model_trust(*p, saved.string() + " (measured for scenes[" + std::to_string(run.scene_index) + "])",
                      spec.accept_model_error);
    return p;
  };
  // Every configuration still to run is checked before the first run: each scene loads with
  // its overrides, each tiling fits its scene's image.
  auto check_runs = [&](const std::set<std::string>& done) {
    for (const auto& run : spec.runs) {
      if (done.count(run.key())) continue;
      const auto& sc = scene_job(run).scene();
      if (!run.profile_path.empty() && !scenes[run.scene_index].profile)  // read and checked now, not at its run
        scenes[run.scene_index].profile = scene_profile(run, scene_job(run));
      try {
        (void)sched::make_fitting_tiles(sc.width, sc.height, run.tile_spec);
      } catch (const sched::TileGridError& e) {
        throw parz::InputError(a.spec + ": " + run.origin + ": " + e.what() + " (scene " + run.scene + ")");
      }
    }
  };
  if (a.dry_run) {
    check_runs({});
    // the estimate: one timed single-thread frame per scene, divided by the threads a run has
    // (a real run cannot go faster than the cores); a profile (about 8 frames: 3 calibration
    // grids, 2 passes, smaller shafts) per scene for the simulated modes; 10 ms a simulated run
    std::map<std::size_t, double> frame_s;
    std::set<std::pair<std::size_t, std::string>> references;  // real runs: the common bound's two passes per tiling
    double est = 0;
    for (const auto& run : spec.runs) {
      if (!frame_s.count(run.scene_index)) {
        RenderOptions o;
        o.policy = "fifo";
        o.check = false;
        frame_s[run.scene_index] = scene_job(run).run(o).report["frame_s"].get<double>();
        if (run.mode != "real" && run.profile.empty()) est += 8 * frame_s[run.scene_index];  // measuring its profile
      }
      const double cores = std::max(1u, std::thread::hardware_concurrency());
      if (run.mode == "real") {
        est += frame_s[run.scene_index] / std::min<double>(run.threads, cores) * 1.6;  // + serial check
        if (references.insert({run.scene_index, run.tiles}).second) est += 2 * frame_s[run.scene_index];
      } else if (run.mode == "emulated") est += 2 * frame_s[run.scene_index] * spec.emulate_scale / run.threads;
      else est += 0.01;
    }
    std::printf("%s: %zu runs (%zu scenes), mode %s; estimated %.1f s (from one timed frame per scene)\n",
                a.spec.c_str(), total, spec.scenes, spec.runs.empty() ? "-" : spec.runs.front().mode.c_str(), est);
    return 0;
  }
  if (a.out.empty()) throw parz::OutputError("sweep: give --out DIR");
  const fs::path dir(a.out), results = dir / "results.jsonl";
  std::error_code ec;
  const bool have_results = fs::symlink_status(results, ec).type() != fs::file_type::not_found;
  if (have_results && !a.resume)
    throw parz::OutputError(results.string() + " exists: give --resume to continue that sweep, or another --out");
  std::set<std::string> done;
  for (const auto& line : load_results(results, false)) done.insert(line["key"].get<std::string>());
  check_runs(done);  // before the directory is made: a bad spec leaves nothing
  fs::create_directories(dir / "runs");
  const DirLock lock(dir);  // held to the end: a second sweep into DIR is refused, naming this one
  done.clear();             // read again under the lock, and a torn last line cut
  for (const auto& line : load_results(results, true)) done.insert(line["key"].get<std::string>());
  if (spec.images) {
    sweep::require_image_io();  // a broken installation fails before the sweep, not at its first image
    fs::create_directories(dir / "images");
  }
  std::size_t skipped = 0;
  for (const auto& run : spec.runs) skipped += done.count(run.key());
  if (a.resume)
    std::printf("resume: %zu of %zu runs already recorded in %s, skipped\n", skipped, total, results.c_str());

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {
  }, old_term{};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  const int fd = ::open(results.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd < 0) throw parz::OutputError(results.string() + ": cannot open for appending");
  Progress progress(total, skipped);
  const auto& reg = policies::builtin_registry();
  std::size_t ran = 0;
  bool interrupted = false;
  for (const auto& run : spec.runs) {
    if (g_stop) {
      interrupted = true;
      break;
    }
    const std::string key = run.key();
    if (done.count(key)) continue;
    const RenderJob& job = scene_job(run);
    const std::string policy_spec = run.params.empty() ? run.policy : run.policy + ":" + run.params;
    json r;
    fs::path image_file;  // this run's outputs are removed again when its line cannot be recorded
    if (run.mode == "real") {
      RenderOptions o;
      o.policy = policy_spec;
      o.threads = run.threads;
      o.tiles = run.tile_spec;
      auto res = job.run(o);
      r = std::move(res.report);
      if (spec.images) {
        image_file = dir / "images" / (key + ".exr");
        sweep::write_image(res.image, image_file);
      }
    } else {
      auto& st = scenes[run.scene_index];
      if (!st.profile) st.profile = scene_profile(run, job);
      const auto tiles = sched::make_fitting_tiles(st.profile->width, st.profile->height, run.tile_spec);
      auto policy = reg.create(policy_spec);
      sched::Trace trace;
      if (run.mode == "simulated") {
        trace = analysis::simulate(*policy, *st.profile, tiles, run.threads);
      } else {
        trace = analysis::emulate(*policy, *st.profile, tiles, run.threads, spec.emulate_scale);
      }
      r = simulated_run(trace, *policy, run.mode, run.scene, *st.profile, run.tile_spec, tiles.size());
      analysis::add_common_bound(r, analysis::common_bound(*st.profile, tiles, run.threads));
    }
    r["sweep"] = run.config();
    r["sweep"]["key"] = key;
    const fs::path run_file = dir / "runs" / (key + ".json");
    write_json_file(r, run_file);
    const std::string line = parz::dump_for_file(result_line(run, r), -1) + "\n";
    const ssize_t wrote = ::write(fd, line.data(), line.size());
    if (wrote != static_cast<ssize_t>(line.size())) {
      const int err = wrote < 0 ? errno : ENOSPC;
      if (wrote > 0 && ::ftruncate(fd, ::lseek(fd, 0, SEEK_END) - wrote) != 0) {
        // left torn: the next --resume cuts a last line without its newline
      }
      ::close(fd);
      fs::remove(run_file, ec);  // nothing of a run that is not recorded
      if (!image_file.empty()) fs::remove(image_file, ec);
      throw parz::OutputError(results.string() + ": append failed: " + std::strerror(err) +
                              "; the run was not recorded (resume once there is room)");
    }
    done.insert(key);
    ++ran;
    progress.step(run.scene + ", " + run.policy + ", " + std::to_string(run.threads) +
                  (run.threads == 1 ? " thread, " : " threads, ") + run.tiles);
  }
  progress.finish_line();
  ::close(fd);
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);

  // results.csv and report.html: the current spec's recorded runs, in spec order
  std::map<std::string, json> by_key;
  for (auto& line : load_results(results, false)) {
    std::string key = line["key"].get<std::string>();  // before the move: `a[f(x)] = move(x)` reads x last
    by_key[key] = std::move(line);
  }
  std::ostringstream csv;
  const auto& cols = sweep_csv_columns();
  for (std::size_t i = 0; i < cols.size(); ++i) csv << (i ? "," : "") << cols[i];
  csv << "\n";
  std::vector<json> runs;
  for (const auto& run : spec.runs) {
    const auto it = by_key.find(run.key());
    if (it == by_key.end()) continue;
    const json& l = it->second;
    for (std::size_t i = 0; i < cols.size(); ++i) {
      const std::string& c = cols[i];
      json v = l.contains(c) ? l[c] : (l["counters"].contains(c) ? l["counters"][c] : json());
      csv << (i ? "," : "") << csv_field(v);
    }
    csv << "\n";
    const fs::path run_file = dir / "runs" / (run.key() + ".json");
    std::error_code ec;
    if (fs::exists(run_file, ec)) runs.push_back(parz::read_json_file(run_file));
  }
  write_text_file(csv.str(), (dir / "results.csv").string());
  if (!runs.empty()) {
    analysis::ReportOptions ro;
    ro.title = "parzsweep sweep: " + a.spec;
    write_text_file(analysis::html_report(runs, ro), (dir / "report.html").string());
  }
  const std::size_t recorded = runs.size();
  if (interrupted) {
    std::printf(
        "interrupted: %zu of %zu runs recorded (%zu this time); resume with:\n  parzsweep sweep %s --out %s --resume\n",
        recorded, total, ran, shell_word(a.spec).c_str(), shell_word(a.out).c_str());
    return 130;
  }
  std::printf(
      "%zu runs (%zu run now, %zu recorded before); results in %s/: results.jsonl, results.csv, runs/, report.html\n",
      total, ran, skipped, a.out.c_str());
  return 0;
}

}  // namespace parz::app
