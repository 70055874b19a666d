// Validation of a run.json record before anything is drawn from it. A report reads files
// that anyone may have edited: every value it uses is checked by type and range here (the
// rects against the run's own image, the workers against its thread count), so that the
// drawing code can index arrays and print numbers without a second thought, and so that
// no string from a file reaches the page except through the escaping of html_report.
#pragma once
#include <nlohmann/json.hpp>

#include <string>

namespace parz::analysis {

/// Most workers a record may declare: what `simulate --ranks 1024 --threads 1024` writes.
inline constexpr long long kMaxRecordWorkers = 1024LL * 1024;
/// Largest image side a record may declare (the kernel's own limit is far below).
inline constexpr long long kMaxRecordSide = 1LL << 20;

/// Throws InputError "`source`: KEY: what is wrong" (e.g.
/// "runs/a.json: tasks[3].rect[2]: must be an integer in 0..256 (the image's width)") for
/// the first value the report could not use. Absent optional keys are fine.
void check_run_record(const nlohmann::json& run, const std::string& source);

}  // namespace parz::analysis
