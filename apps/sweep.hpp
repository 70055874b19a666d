// Scripted policy sweeps (`parzsweep sweep`): a spec (JSON) expands to a run set, the product
// of scenes x policies (with parameter grids) x threads x tilings x repetitions, minus
// excludes; each run is keyed by a hash of its resolved configuration, so a resumed sweep
// skips exactly the runs already recorded and an edited spec reruns exactly what changed.
// Results are appended to results.jsonl (one flushed line per run; a torn last line is
// detected and dropped), rewritten as results.csv, and turned into report.html.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "parz/scheduling/rect.hpp"

namespace parz::app {

/// Most runs one spec may expand to (counted before expanding; 10^5 simulated runs take
/// about 20 minutes here, real ones far longer): split a larger study into several specs.
inline constexpr std::uint64_t kMaxSweepRuns = 100000;

/// One run of a sweep, resolved.
struct SweepRun {
  std::string scene;                              ///< the scene file as the spec names it
  std::filesystem::path scene_path;               ///< resolved against the spec's directory
  nlohmann::json set = nlohmann::json::object();  ///< --set-style overrides, "key.path": value
  std::string policy;                             ///< registry name
  std::string params;  ///< resolved parameters, "k=v,..." (every parameter, defaults included)
  int threads = 1;
  std::string tiles;  ///< as in the spec: "8x8" (count) or "tile:32x32" (pixel size)
  sched::TileSpec tile_spec;
  std::string mode = "real";    ///< real, simulated, emulated
  int repeat = 0;               ///< repetition index, 0-based
  std::size_t scene_index = 0;  ///< which scene entry (for loading each scene once)
  std::string origin;           ///< the spec entries that made it: "scenes[0], policies[2], threads[1], tiles[0]"
  std::string profile;  ///< simulated/emulated: the scene entry's "profile" as the spec names it (empty: measured)
  std::filesystem::path profile_path;  ///< resolved against the spec's directory
  nlohmann::json config() const;       ///< the resolved configuration (what the key hashes)
  std::string key() const;             ///< 16 hex digits: FNV-1a 64 of config().dump()
};

struct SweepSpec {
  std::vector<SweepRun> runs;
  bool images = false;  ///< write each real run's image
  double emulate_scale = 20;
  bool accept_model_error = false;  ///< simulate on profiles whose model misses its held-out goal
  std::size_t scenes = 0;
};

/// Parse and expand a spec; every error names its JSON path, e.g.
/// "policies[2]: unknown parameter 'quantm_ms' of timestamp-resplit; valid: ...". Throws
/// parz::InputError (bad spec) before anything runs.
SweepSpec parse_sweep_spec(const nlohmann::json& spec, const std::filesystem::path& spec_dir);

/// The metrics every results.jsonl line carries (besides its configuration and counters).
inline constexpr const char* kResultMetrics[] = {"frame_s",
                                                 "makespan_s",
                                                 "lower_bound_s",
                                                 "work_s",
                                                 "efficiency",
                                                 "makespan_over_lb",
                                                 "imbalance_max_over_mean",
                                                 "relative_imbalance",
                                                 "splits",
                                                 "steals",
                                                 "shares"};

/// One results.jsonl record the sweep can use (an object with a 16-hex-digit key, counters
/// and the metrics results.csv reads); InputError "`where`: ..." otherwise.
void check_result_line(const nlohmann::json& line, const std::string& where);
/// The complete lines of results.jsonl text, each checked; any bad line is an InputError
/// "NAME:LINE: ..." (blank lines included). `end` receives where the complete lines end:
/// before it is a torn last line (no newline) when `end` < text.size().
std::vector<nlohmann::json> parse_results(std::string_view text, const std::string& name, std::size_t& end);

/// The documented results.csv columns, in order.
const std::vector<std::string>& sweep_csv_columns();

}  // namespace parz::app
