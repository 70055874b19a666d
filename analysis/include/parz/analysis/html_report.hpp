// The load-imbalance report (design §5): from run.json records (real, simulated or emulated),
// one self-contained HTML file with the per-policy table, a Gantt chart per run (a lane per
// worker, a bar per task, split/steal/share marks), a tile-cost heat map (over the image when
// one is given), and speedup and efficiency curves against P. SVG is written by the small
// writer here (no library needed for rectangles, lines and text). Also the Chrome
// trace-event export (Perfetto, chrome://tracing). Pure functions: thread-safe.
#pragma once
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace parz::analysis {

/// Which runs to draw: "policy=job-sharing,P=64" as key=value pairs that must all hold. Keys:
/// policy (the name, or the name with its parameters), P (or threads), mode, scene, tiles.
using RunSelector = std::vector<std::pair<std::string, std::string>>;
/// Parse a selector; UsageError naming an unknown key or a pair without '='.
RunSelector parse_run_selector(const std::string& text);
/// Whether `run` matches every pair of `selector`.
bool run_matches(const RunSelector& selector, const nlohmann::json& run);
/// Whether `run` matches any selector of `selection`.
bool run_selected(const std::vector<RunSelector>& selection, const nlohmann::json& run);

struct ReportOptions {
  std::string title = "parzsweep load-balance report";
  std::string image_png;           ///< bytes of a PNG of the frame, drawn under the heat map (optional)
  std::size_t max_gantt = 24;      ///< Gantt charts for at most this many runs (the rest: table only)
  std::vector<RunSelector> gantt;  ///< draw the runs matching any of these (empty: the first runs)
};

/// One self-contained HTML page (XHTML, so that XML parsers read it too).
std::string html_report(const std::vector<nlohmann::json>& runs, const ReportOptions& options = {});

/// SVG pieces, each a complete <svg> element.
std::string gantt_svg(const nlohmann::json& run);
std::string heatmap_svg(const nlohmann::json& run, const std::string& image_png = {});
std::string curves_svg(const std::vector<nlohmann::json>& runs,
                       const std::string& metric);  ///< "speedup" or "efficiency"

/// The run's tasks as Chrome trace events: one track per worker, a slice per task with its
/// rect and counters as args, instant events for splits, steals and shares.
nlohmann::json chrome_trace(const nlohmann::json& run);

/// Standard base64 of `bytes`.
std::string base64(const std::string& bytes);

}  // namespace parz::analysis
