// `parzsweep report`: run.json files (real, simulated, emulated) into one self-contained HTML
// report, and a run's Chrome trace.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "commands.hpp"
#include "parz/analysis/html_report.hpp"
#include "parz/analysis/report.hpp"
#include "parz/analysis/run_check.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/output.hpp"
#include "render_job.hpp"

namespace parz::app {
namespace fs = std::filesystem;
using nlohmann::json;

std::string read_file(const std::string& path, const std::string& kind) {
  return parz::read_regular_file(path, kind, std::uint64_t{1} << 30);
}

void write_text_file(const std::string& text, const std::string& path) { parz::write_file_atomically(path, text); }

std::vector<json> read_runs(const std::vector<std::string>& inputs) {
  std::vector<json> runs;
  auto add = [&](const fs::path& f, bool from_dir) {
    json j;
    try {
      j = parz::read_json_file(f);
    } catch (const parz::InputError&) {
      if (from_dir) return;  // other JSON files may share the directory
      throw;
    }
    if (!j.is_object() || !j.contains("makespan_s") || !j.contains("tasks")) {
      if (from_dir) return;
      throw parz::InputError(f.string() + ": not a run.json (no 'makespan_s' and 'tasks')");
    }
    // a record is refused whole (InputError), naming its file and key, before anything is drawn
    analysis::check_run_record(j, parz::short_text(f.string(), 400));
    runs.push_back(std::move(j));
  };
  for (const auto& given : inputs) {
    std::error_code ec;
    fs::path in = given;
    // a sweep's output directory: its run.json files are in runs/
    if (fs::is_directory(in, ec) && fs::exists(in / "results.jsonl", ec) && fs::is_directory(in / "runs", ec))
      in /= "runs";
    if (fs::is_directory(in, ec)) {
      std::vector<fs::path> files;
      for (const auto& e : fs::directory_iterator(in)) {
        if (e.path().extension() != ".json") continue;
        std::error_code fec;
        if (!e.is_regular_file(fec)) {  // a FIFO or device named *.json would block or never end
          std::fprintf(stderr, "report: skipping %s: not a regular file\n",
                       parz::short_text(e.path().string(), 400).c_str());
          continue;
        }
        files.push_back(e.path());
      }
      std::sort(files.begin(), files.end());
      for (const auto& f : files) add(f, true);
    } else {
      add(in, false);
    }
  }
  if (runs.empty()) throw parz::InputError("report: no run.json records found in the inputs");
  return runs;
}

analysis::ReportOptions report_options(const ReportArgs& a) {
  analysis::ReportOptions o;
  if (!a.title.empty()) o.title = a.title;
  o.max_gantt = static_cast<std::size_t>(a.max_gantt);
  for (const auto& g : a.gantt)
    o.gantt.push_back(analysis::parse_run_selector(g));  // a bad one: exit 2, before reading
  if (!a.image.empty()) {
    o.image_png = read_file(a.image, "PNG image");
    if (o.image_png.size() < 8 || o.image_png.compare(1, 3, "PNG") != 0)
      throw parz::InputError(a.image + ": not a PNG file");
  }
  return o;
}

int cmd_report(const ReportArgs& a) {
  if (!a.out.empty()) check_output_path(a.out, {".html"});
  if (!a.trace.empty()) check_output_path(a.trace, {".json"});
  return write_report(read_runs(a.inputs), a);
}

int write_report(const std::vector<json>& runs, const ReportArgs& a) {
  if (runs.empty()) throw parz::InputError("report: no run.json records found in the inputs");
  if (!a.out.empty()) check_output_path(a.out, {".html"});
  if (!a.trace.empty()) check_output_path(a.trace, {".json"});
  const analysis::ReportOptions o = report_options(a);
  // the run --trace exports: the first the --gantt selection names, else the first; found
  // before anything is written
  const json* traced = &runs.front();
  if (!o.gantt.empty()) {
    const auto it =
        std::find_if(runs.begin(), runs.end(), [&](const json& r) { return analysis::run_selected(o.gantt, r); });
    traced = it == runs.end() ? nullptr : &*it;
    if (!traced && !a.trace.empty()) throw parz::InputError("report --trace: no run matches the --gantt selection");
  }
  std::printf("%zu run%s\n", runs.size(), runs.size() == 1 ? "" : "s");
  for (const auto& key : analysis::report_keys()) {  // what the report would label "?"
    const auto n = std::count_if(runs.begin(), runs.end(), [&](const json& r) { return !r.contains(key); });
    if (n > 0)
      std::fprintf(
          stderr, "report: warning: %zu of %zu runs lack the key '%s' (labelled '?'; analysis::run_record writes it)\n",
          static_cast<std::size_t>(n), runs.size(), key.c_str());
  }
  if (!a.out.empty()) {
    write_text_file(analysis::html_report(runs, o), a.out);
    std::printf("wrote %s\n", a.out.c_str());
  }
  if (!a.trace.empty()) {
    write_json_file(analysis::chrome_trace(*traced), a.trace);
    std::printf("wrote %s (Chrome trace of %s at P = %d, %s; open in Perfetto or chrome://tracing)\n", a.trace.c_str(),
                traced->value("policy", std::string("?")).c_str(), static_cast<int>(traced->value("threads", 1)),
                traced->value("mode", std::string("real")).c_str());
  }
  return 0;
}

}  // namespace parz::app
