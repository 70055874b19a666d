// libFuzzer target: a run.json through the strict reader and the record check, and a record
// that passes through every drawing of the report (HTML with its Gantt chart, heat map and
// curves; the Chrome trace): whatever the file holds, the page is built without a crash, a
// sanitizer report or a runaway allocation.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "parz/analysis/html_report.hpp"
#include "parz/analysis/run_check.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  nlohmann::json j;
  try {
    j = parz::parse_json(text, "run.json");
    parz::analysis::check_run_record(j, "run.json");
  } catch (const parz::InputError&) {
    return 0;
  } catch (const std::invalid_argument&) {
    return 0;
  }
  (void)parz::analysis::html_report({j, j});
  (void)parz::analysis::chrome_trace(j).dump();
  return 0;
}
