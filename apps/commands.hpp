// The study commands (profile, simulate, report), one function each; main.cpp parses the
// command line and calls them. Each returns the process exit code and throws the library's
// exceptions, which main turns into one line and an exit code.
#pragma once
#include <atomic>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "defaults.hpp"
#include "parz/base/error.hpp"
#include "parz/analysis/cost_model.hpp"
#include "parz/analysis/html_report.hpp"
#include "parz/scheduling/policy.hpp"
#include "parz/scheduling/rect.hpp"

namespace parz::app {

// The CLI's exit codes (main.cpp's help lists them), one per kind of error (parz/base/error.hpp).
inline constexpr int kExitInput = static_cast<int>(ErrorKind::input);    // bad scene, volume or parameter value
inline constexpr int kExitUsage = static_cast<int>(ErrorKind::usage);    // unknown command, option, policy or parameter
inline constexpr int kExitOutput = static_cast<int>(ErrorKind::output);  // output not writable
inline constexpr int kExitInternal = static_cast<int>(ErrorKind::internal);  // a bug: please report

int cmd_demo(const std::string& dir, const std::vector<std::string>& sets);

struct ProfileArgs {
  std::string scene, out;
  std::vector<std::string> sets;
  std::vector<int> sizes;  ///< calibration tile sides (empty: the library's default)
  int repeat = 2;
  bool validate = false;
};
int cmd_profile(const ProfileArgs& a);

struct SimulateArgs {
  std::string scene, out, policies = defaults::kSimulatePolicies, threads = defaults::kSimulateThreads;
  std::vector<std::string> profiles;  ///< --profile, repeatable: a sequence of frames (e.g. a camera orbit)
  std::string cost_image;             ///< --cost-image: a per-pixel seconds image instead of a scene
  double task_cost_us = -1;           ///< with cost_image: per-task cost; < 0: the measured framework overhead
  std::vector<std::string> sets;
  sched::TileSpec tiles = sched::TileSpec::by_count(8, 8);
  bool emulate = false;
  double scale = 20;
  std::uint64_t seed = 1;
  double jitter = 0;  ///< simulated: relative noise on each band's price (analysis::SimOptions::jitter)
  int runs = 1;       ///< each case run this many times (seeds seed..seed+runs-1); the median run is recorded
  int frames = 1;     ///< times the sequence is played per case on one policy object; the last frame is recorded
  std::string ranks;  ///< --ranks R1,R2,...: simulate R ranks x --threads each (rank level)
  std::vector<std::string> distribute;       ///< with --ranks: rank strategies (default: every one)
  double latency_us = 20, gbytes_per_s = 1;  ///< with --ranks: the message model
  bool accept_model_error = false;           ///< simulate on a profile whose model misses its held-out goal
  analysis::SyncCharge synchronisation = analysis::SyncCharge::machine;  ///< --synchronisation
};
int cmd_simulate(const SimulateArgs& a);

/// The run.json record of a simulated or emulated frame: frame metrics and the keys a real
/// run has (mode, scene, policy, params, threads, tiles, tile_count, image).
nlohmann::json simulated_run(const sched::Trace& trace, const sched::Policy& policy, const std::string& mode,
                             const std::string& source, const analysis::Profile& profile, const sched::TileSpec& tiles,
                             std::size_t tile_count, analysis::SyncCharge sync = analysis::SyncCharge::machine);
/// A PROFILE.json (throws parz::InputError naming the file and the key).
analysis::Profile read_profile(const std::string& path);
/// A profile's model must meet its held-out goal (Profile::model_warning) to be simulated on:
/// throws parz::InputError naming `name` and what missed, unless `accept` (--accept-model-error)
/// or PARZSWEEP_ACCEPT_MODEL_ERROR=1 in the environment, which print the warning instead.
void check_model_trust(const analysis::Profile& profile, const std::string& name, bool accept);
/// A sequence of profiles must share one image size: throws parz::InputError naming the
/// first that does not (names[i] is how the caller calls profile i). Returns the label of the
/// sequence's runs: `first_source`, plus " (+N more frames)" for more than one.
std::string check_sequence(std::span<const analysis::Profile> sequence, const std::vector<std::string>& names,
                           const std::string& first_source);

/// How simulate_runs runs each case.
struct RunSettings {
  bool emulate = false;  ///< the real executor and threads (P <= 256) on a sleeping renderer
  double scale = 20;     ///< emulation: sleep this many times the modelled cost
  std::uint64_t seed = 1;
  int laps = 1;       ///< times the sequence is played on one policy object; the last frame is recorded
  double jitter = 0;  ///< simulated only: analysis::SimOptions::jitter
  const std::atomic<bool>* cancel = nullptr;  ///< optional: set, the study stops with analysis::Cancelled
                                              ///< (between frames; within 50 ms in an emulated one)
  analysis::SyncCharge sync = analysis::SyncCharge::machine;  ///< simulated: SimOptions::synchronisation
  int runs = 1;  ///< > 1: the case is run this many times (seeds seed, seed+1, ...; one policy object
                 ///< each) and the run with the median makespan is recorded (the lower middle for
                 ///< an even count), with every run's makespan under "runs_makespan_s"
};

/// Every spec x thread count on a sequence of profiles (one profile: a still frame; several:
/// an animation or camera orbit, same image size), simulated (or emulated on real threads,
/// P <= 256). Each case plays the sequence `laps` times on one policy object (policies may
/// learn from the previous frame) and returns the last frame's run.json record, with "mode"
/// set; `each` (optional) sees every record, `each_frame` (optional) one summary per frame of
/// the last lap: makespan, the run's lower bound, and bound_s, the tiles' modelled work as one
/// task each over P (no schedule of these tiles does less work). runs > 1 takes one profile
/// (throws std::invalid_argument otherwise: a sequence's per-frame records would mix runs).
std::vector<nlohmann::json> simulate_runs(std::span<const analysis::Profile> sequence, const std::string& source,
                                          const std::vector<std::string>& specs, const std::vector<int>& threads,
                                          const sched::TileSpec& tiles, const RunSettings& settings,
                                          const std::function<void(const nlohmann::json&)>& each = {},
                                          const std::function<void(const nlohmann::json&)>& each_frame = {});

struct ReportArgs {
  std::vector<std::string> inputs;  ///< run.json files or directories of them
  std::string out, trace, image, title;
  std::vector<std::string> gantt;  ///< --gantt selectors: the runs to draw (and to --trace)
  int max_gantt = 24;
};
int cmd_report(const ReportArgs& a);
/// The report's options from --title, --max-gantt, --gantt (a bad selector: UsageError) and
/// --image (InputError unless a PNG).
analysis::ReportOptions report_options(const ReportArgs& a);
/// What cmd_report does once its inputs are read: a.out (HTML) and a.trace (the Chrome trace
/// of the first run --gantt selects) from `runs` (the Python module passes run dicts too).
int write_report(const std::vector<nlohmann::json>& runs, const ReportArgs& a);
/// run.json records from files and directories (sorted by name within a directory).
std::vector<nlohmann::json> read_runs(const std::vector<std::string>& inputs);
/// Read a whole regular file of at most 1 GiB (throws parz::InputError naming it; `kind`
/// says what it should be: "PNG image").
std::string read_file(const std::string& path, const std::string& kind);
/// Write `text` to `path` through a temporary name (nothing half-written).
void write_text_file(const std::string& text, const std::string& path);

struct SweepArgs {
  std::string spec, out;
  bool resume = false, dry_run = false;
};
int cmd_sweep(const SweepArgs& a);

/// "all" or "a,b:k=v,k2=v,c": policy specs (a token with '=' and no ':' continues the
/// previous spec's parameters). Throws sched::PolicyError for an unknown name or parameter.
std::vector<std::string> parse_policy_list(const std::string& text);
/// "1,2,4": thread counts in 1..1024. Throws std::invalid_argument naming the bad item.
std::vector<int> parse_thread_list(const std::string& text, const std::string& option = "--threads");

}  // namespace parz::app
