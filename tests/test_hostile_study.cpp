// Hostile input, second round (docs/hardening.md): the report and its run.json inputs,
// sweeps and their results.jsonl, profiles and simulate, threads the system refuses, inputs
// that are FIFOs or devices, and the newer volume readers (VTI, NIfTI). Each case is one a
// campaign found: it asserts the exit code, what the error line names, and what is left.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "parz/analysis/html_report.hpp"
#include "parz/analysis/run_check.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/sweep/volume_io.hpp"
#include "hostile_support.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace parz;
using Catch::Matchers::Contains;
using nlohmann::json;
using namespace parz::test::hostile;

namespace {

/// A scene and its profile in `dir` (scene.json, p.json).
void make_profile(const test::ScratchDir& dir) {
  test::write_text(dir / "scene.json", small_scene().dump());
  const auto r = cli("profile " + q(dir / "scene.json") + " --out " + q(dir / "p.json"), dir.path());
  INFO(r.err);
  REQUIRE(r.code == 0);
}

json read_json(const fs::path& p) { return json::parse(test::read_text(p)); }

std::vector<std::string> lines_of(const fs::path& p) {
  std::vector<std::string> out;
  std::ifstream in(p);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

}  // namespace

TEST_CASE("a run.json is validated by type and range before the report draws it", "[hostile][report]") {
  test::ScratchDir dir("hostile2");
  make_profile(dir);
  auto r = cli("simulate --profile " + q(dir / "p.json") + " --policies fifo,static --threads 2 --tiles 4x4 --out " +
                   q(dir / "sim"),
               dir.path());
  REQUIRE(r.code == 0);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir / "sim")) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() == 2);
  const json good = read_json(files[1]);
  struct Case {
    std::function<void(json&)> edit;
    std::string key;
  };
  const std::vector<Case> cases = {
      // the script injection: a string in a rect of a run that is not the first
      {[](json& j) { j["tasks"][0]["rect"][2] = "</title></svg><script>alert(1)</script>"; },
       "tasks[0].rect[2]: must be an integer"},
      {[](json& j) {
         j["tasks"][0]["rect"] = {0, 0};
       },
       "tasks[0].rect: must be [x0, y0, x1, y1]"},
      {[](json& j) { j["tasks"][0].erase("rect"); }, "tasks[0].rect: missing"},
      {[](json& j) { j["tasks"][0]["rect"][0] = -5; }, "tasks[0].rect[0]: must be an integer in 0..32"},
      {[](json& j) { j["tasks"][0]["rect"][3] = 25; }, "tasks[0].rect[3]: must be an integer in"},
      {[](json& j) {
         j["threads"] = 1e8;
         j["threads_per_rank"] = 1;
       },
       "threads: must be an integer in 1..1048576"},
      {[](json& j) { j["threads"] = 2147483647; }, "threads: must be an integer in 1..1048576"},
      {[](json& j) {
         j["threads"] = 4096;
         j["threads_per_rank"] = 1;
       },
       "threads_per_rank: gives more than 1024 ranks"},
      {[](json& j) { j["policy"] = 3; }, "policy: must be a string"},
      {[](json& j) { j["mode"] = json::array(); }, "mode: must be a string"},
      {[](json& j) { j["tasks"] = "many"; }, "tasks: must be an array"},
      {[](json& j) { j["events"] = 5; }, "events: must be an array"},
      {[](json& j) { j["tasks"][0]["worker"] = "w"; }, "tasks[0].worker: must be an integer in 0..1"},
      {[](json& j) { j["tasks"][0]["worker"] = 7; }, "tasks[0].worker: must be an integer in 0..1"},
      {[](json& j) { j["makespan_s"] = "fast"; }, "makespan_s: must be a number"},
      {[](json& j) { j["tasks"][0]["counters"]["points"] = "x"; }, "tasks[0].counters.points: must be a number"},
  };
  for (const auto& c : cases) {
    json j = good;
    c.edit(j);
    test::write_text(files[1], j.dump());
    r = cli("report " + q(dir / "sim") + " --out " + q(dir / "r.html"), dir.path());
    INFO("expected: " << c.key << "\nstderr: " << r.err);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains(files[1].filename().string() + ": " + c.key));
    check_one_line(r);
    CHECK_FALSE(fs::exists(dir / "r.html"));
    // the library refuses the record too (a user of analysis::html_report without the CLI)
    CHECK_THROWS_AS(analysis::html_report({good, j}), parz::InputError);
  }
  // strings from a record reach the page escaped
  json j = good;
  j["policy"] = "</title><script>x</script>";
  j["scene"] = "a&b\"<c>";
  test::write_text(files[1], j.dump());
  r = cli("report " + q(dir / "sim") + " --out " + q(dir / "r.html"), dir.path());
  REQUIRE(r.code == 0);
  const std::string html = test::read_text(dir / "r.html");
  CHECK(html.find("<script") == std::string::npos);
  CHECK_THAT(html, Contains("&lt;/title&gt;&lt;script&gt;"));
  // found by fuzz_report: a task with a start and no end made the heat map's colour NaN (UB)
  j = good;
  j["tasks"][0].erase("end_s");
  j["tasks"][0]["start_s"] = 1.0;
  CHECK(analysis::heatmap_svg(j).find("nan") == std::string::npos);
  // found by fuzz_report: an event without a rect was read past in the Chrome trace (ASan)
  j = good;
  j["events"] = {{{"kind", "steal"}, {"worker", 1}, {"other", 0}, {"t_s", 1e-6}}};
  CHECK(analysis::chrome_trace(j)["traceEvents"].back()["args"]["rect"].is_null());
  // times beyond 1e9 s overflowed the report's differences
  j = good;
  j["tasks"][0]["end_s"] = 1e300;
  CHECK_THROWS_WITH(analysis::check_run_record(j, "r.json"),
                    Contains("r.json: tasks[0].end_s: must be a finite number in"));
  // a record that declares a million workers and uses two: the trace names only those two
  j = good;
  j["threads"] = analysis::kMaxRecordWorkers;
  const json trace = analysis::chrome_trace(j);
  int names = 0;
  for (const auto& e : trace["traceEvents"]) names += e["name"] == "thread_name";
  CHECK(names <= 2);
}

TEST_CASE("report: FIFOs and devices are refused at once, and skipped in a directory", "[hostile][report]") {
  test::ScratchDir dir("hostile2");
  make_profile(dir);
  REQUIRE(cli("simulate --profile " + q(dir / "p.json") + " --policies fifo --threads 2 --out " + q(dir / "sim"),
              dir.path())
              .code == 0);
  REQUIRE(::mkfifo((dir / "sim" / "zz.json").c_str(), 0600) == 0);  // a FIFO named *.json hung `report DIR`
  auto r = cli("report " + q(dir / "sim") + " --out " + q(dir / "r.html"), dir.path(), "timeout 60");
  INFO(r.err);
  CHECK(r.code == 0);
  CHECK_THAT(r.err, Contains("zz.json: not a regular file"));
  fs::remove(dir / "sim" / "zz.json");
  REQUIRE(::mkfifo((dir / "fifo.json").c_str(), 0600) == 0);
  const std::vector<std::string> commands = {
      "report " + q(dir / "fifo.json") + " --out " + q(dir / "x.html"),
      "report " + q(dir / "sim") + " --image " + q(dir / "fifo.json") + " --out " + q(dir / "x.html"),
      "render " + q(dir / "fifo.json") + " --out " + q(dir / "x.png"),
      "simulate --profile " + q(dir / "fifo.json") + " --out " + q(dir / "s2"),
      "sweep " + q(dir / "fifo.json") + " --dry-run",
      "render /dev/zero --out " + q(dir / "x.png"),
      "simulate --profile /dev/zero --out " + q(dir / "s2"),
  };
  for (const auto& c : commands) {
    const auto start = std::chrono::steady_clock::now();
    r = cli(c, dir.path(), "timeout 60");
    INFO(c << "\n" << r.err);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("not a regular file"));
    check_one_line(r);
    CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(30));  // refused, not timed out
  }
  r = cli("report " + q(dir / "sim") + " --image " + q(dir.path()) + " --out " + q(dir / "x.html"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("is a directory, not a PNG image"));
  // JSON inputs have a size cap: checked from the file's size, before reading
  CHECK_THROWS_WITH(parz::read_regular_file(dir / "p.json", "profile", 10),
                    Contains("more than the 0 MiB a profile may have"));
}

TEST_CASE("sweep resume refuses a damaged results.jsonl and cuts only a torn last line", "[hostile][sweep]") {
  test::ScratchDir dir("hostile2");
  test::write_text(dir / "scene.json", small_scene().dump());
  const json spec = {{"scenes", {"scene.json"}},
                     {"policies", {"fifo", "static"}},
                     {"threads", {1, 2}},
                     {"tiles", {"4x4"}},
                     {"mode", "simulated"}};
  test::write_text(dir / "spec.json", spec.dump());
  const std::string run = "sweep " + q(dir / "spec.json") + " --out " + q(dir / "out");
  REQUIRE(cli(run, dir.path()).code == 0);
  const fs::path results = dir / "out" / "results.jsonl";
  const auto good = lines_of(results);
  REQUIRE(good.size() == 4);
  auto write_lines = [&](const std::vector<std::string>& lines, const std::string& tail = "") {
    std::string t;
    for (const auto& l : lines) t += l + "\n";
    test::write_text(results, t + tail);
  };
  struct Case {
    std::vector<std::string> lines;
    std::string message;
  };
  json no_counters = json::parse(good[1]);
  no_counters.erase("counters");
  json number_key = json::parse(good[1]);
  number_key["key"] = 12;
  const std::vector<Case> cases = {
      {{good[0], "", good[2], good[3]}, "results.jsonl:2: blank line"},
      {{good[0], good[1].substr(0, 40), good[2], good[3]}, "results.jsonl:2: malformed JSON"},
      {{good[0], no_counters.dump(), good[2], good[3]}, "results.jsonl:2: 'counters' missing"},
      {{good[0], number_key.dump(), good[2], good[3]}, "results.jsonl:2: 'key' missing or not a string"},
  };
  for (const auto& c : cases) {
    write_lines(c.lines);
    const std::string before = test::read_text(results);
    const auto r = cli(run + " --resume", dir.path());
    INFO(r.err);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains(c.message));
    CHECK(test::read_text(results) == before);  // nothing deleted, nothing rerun
  }
  // a torn last line (no newline) is an interrupted write: cut, and its run done again
  write_lines({good[0], good[1], good[2]}, good[3].substr(0, 30));
  auto r = cli(run + " --resume", dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.err, Contains("dropped the torn last line"));
  CHECK_THAT(r.out, Contains("resume: 3 of 4 runs already recorded"));
  CHECK(lines_of(results).size() == 4);
  // through a symlink: refused, the target untouched
  fs::rename(results, dir / "elsewhere.jsonl");
  fs::create_symlink(dir / "elsewhere.jsonl", results);
  const std::string target = test::read_text(dir / "elsewhere.jsonl");
  r = cli(run + " --resume", dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("is a symbolic link"));
  CHECK(test::read_text(dir / "elsewhere.jsonl") == target);
}

TEST_CASE("sweep specs are checked whole before the first run", "[hostile][sweep]") {
  test::ScratchDir dir("hostile2");
  test::write_text(dir / "scene.json", small_scene().dump());
  auto spec = [](auto edit) {
    json s = {{"scenes", {"scene.json"}},
              {"policies", {"fifo"}},
              {"threads", {1, 2}},
              {"tiles", {"4x4"}},
              {"mode", "simulated"}};
    edit(s);
    return s;
  };
  json big_grid = json::object();
  for (const char* k : {"quantum_ms", "min_rows", "band_rows", "ways"}) {
    json v = json::array();
    for (int i = 1; i <= 40; ++i) v.push_back(i);
    big_grid[k] = v;
  }
  json big_threads = json::array();
  for (int i = 1; i <= 1024; ++i) big_threads.push_back(i);
  struct Case {
    json spec;
    std::string message;
  };
  const std::vector<Case> cases = {
      // 40^4 x 1024 x 5 x 5 = 3.3e10 runs: counted, not built (5.7 GB in 15 s before)
      {spec([&](json& s) {
         s["policies"] = {json{{"policy", "timestamp-resplit"}, {"grid", big_grid}}};
         s["threads"] = big_threads;
         s["tiles"] = {"1x1", "2x2", "3x3", "4x4", "5x5"};
         s["repeat"] = 5;
       }),
       "policies[0].grid: expands to 2560000 parameter combinations, more than the 100000"},
      {spec([&](json& s) {
         s["policies"] = {"fifo", "static", "job-sharing", "work-stealing"};
         s["threads"] = big_threads;
         s["tiles"] = {"1x1", "2x2", "3x3", "4x4", "5x5"};
         s["repeat"] = 20;
       }),
       "spec: expands to 409600 runs"},
      // an unknown parameter in a huge grid is named before any expansion
      {spec([&](json& s) {
         json g = big_grid;
         g["quantm_ms"] = {1};
         s["policies"] = {json{{"policy", "timestamp-resplit"}, {"grid", g}}};
       }),
       "policies[0].grid.quantm_ms[0]: policy 'timestamp-resplit': unknown parameter 'quantm_ms'"},
      {spec([](json& s) { s["policies"] = {"fifo:"}; }), "policies[0]: policy 'fifo': nothing after ':'"},
      {spec([](json& s) {
         s["policies"] = {"fifo", json{{"policy", "fifo"}}};
       }),
       "scenes[0], policies[1], threads[0], tiles[0]: the same run as scenes[0], policies[0], threads[0], tiles[0]"},
      {spec([](json& s) {
         s["exclude"] = {{{"policy", "fifo"}}};
       }),
       "exclude: removes every one of the 2 runs"},
      {spec([](json& s) {
         s["scenes"] = {json{{"file", "scene.json"}, {"set", {{"camera.azimth", 3}}}}};
       }),
       "scenes[0]: scene.json: camera.azimth: unknown key"},
      {spec([](json& s) {
         s["scenes"] = {json{{"file", "scene.json"}, {"set", {{"camera..x", 3}}}}};
       }),
       "scenes[0]: scenes[0].set camera..x=3: empty key"},
      {spec([](json& s) {
         s["tiles"] = {"4x4", "100x4"};
       }),
       "scenes[0], policies[0], threads[0], tiles[1]: tile grid 100x4"},
      {spec([](json& s) { s["tiles"] = {std::string("4\0x4", 4)}; }), "tiles[0]: '4\\x00x4' is not of the form AxB"},
      {spec([](json& s) { s["scenes"] = {"/dev/null"}; }), "scenes[0]: scene file '/dev/null' is not a regular file"},
  };
  for (const auto& c : cases) {
    test::write_text(dir / "spec.json", c.spec.dump());
    for (const std::string& extra : {"--out " + q(dir / "out"), std::string("--dry-run")}) {
      const auto start = std::chrono::steady_clock::now();
      const auto r = cli("sweep " + q(dir / "spec.json") + " " + extra, dir.path());
      INFO("expected: " << c.message << "\nstderr: " << r.err);
      CHECK(r.code == 1);
      CHECK_THAT(r.err, Contains(c.message));
      CHECK_FALSE(r.err.find("--set") != std::string::npos);  // a spec's overrides are not the CLI's --set
      check_one_line(r);
      CHECK_FALSE(fs::exists(dir / "out"));  // refused before anything was made
      CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(60));
    }
  }
}

TEST_CASE("one sweep at a time writes a directory; an unrecorded run leaves no files", "[hostile][sweep]") {
  test::ScratchDir dir("hostile2");
  test::write_text(dir / "scene.json", small_scene().dump());
  // emulated, slowed 5000x: long enough to be caught running
  const json spec = {{"scenes", {"scene.json"}}, {"policies", {"fifo", "static"}},
                     {"threads", {1, 2}},        {"tiles", {"2x2"}},
                     {"mode", "emulated"},       {"emulate_scale", 5000}};
  test::write_text(dir / "spec.json", spec.dump());
  const fs::path out = dir / "o u t";  // a space: the printed resume command must quote it
  const std::string cmd = "'" + std::string(PARZ_CLI_PATH) + "' sweep " + q(dir / "spec.json") + " --out " + q(out);
  const std::string script = "bash -c \"" + cmd + " > '" + (dir / "first.txt").string() + "' 2>&1 & echo \\$! > '" +
                             (dir / "pid.txt").string() + "'\"";
  REQUIRE(std::system(script.c_str()) == 0);
  for (int i = 0; i < 3000 && !(fs::exists(out / ".sweep.lock") && fs::file_size(out / ".sweep.lock") > 0); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const std::string pid = test::read_text(dir / "pid.txt").substr(0, test::read_text(dir / "pid.txt").find('\n'));
  const auto second = cli("sweep " + q(dir / "spec.json") + " --out " + q(out) + " --resume", dir.path());
  std::system(("kill -INT " + pid + "; while kill -0 " + pid + " 2>/dev/null; do sleep 0.05; done").c_str());
  INFO(second.out << second.err);
  CHECK(second.code == 3);
  CHECK_THAT(second.err, Contains("another sweep (pid " + pid + ") is writing this directory"));
  const std::string first = test::read_text(dir / "first.txt");
  INFO(first);
  CHECK_THAT(first, Contains("--out '" + out.string() + "' --resume"));
  CHECK(lines_of(out / "results.jsonl").size() < 4);  // the second one ran nothing

  // a full disk at the append: the run's image and run.json go too (a file-size limit of
  // 4 KiB, results.jsonl filled to just under it; an image and a run.json fit)
  const json one = {
      {"scenes", {"scene.json"}}, {"policies", {"fifo"}}, {"threads", {1}}, {"tiles", {"1x1"}}, {"images", true}};
  test::write_text(dir / "one.json", one.dump());
  REQUIRE(cli("sweep " + q(dir / "one.json") + " --out " + q(dir / "a"), dir.path()).code == 0);
  const std::string line = lines_of(dir / "a" / "results.jsonl").at(0) + "\n";
  std::string filled;
  while (filled.size() + line.size() <= 4000) filled += line;  // /bin/sh's ulimit -f counts 512-byte blocks
  fs::create_directories(dir / "b");
  test::write_text(dir / "b" / "results.jsonl", filled);
  test::write_text(
      dir / "two.json",
      json{{"scenes", {"scene.json"}}, {"policies", {"static"}}, {"threads", {1}}, {"tiles", {"1x1"}}, {"images", true}}
          .dump());
  const auto full =
      cli("sweep " + q(dir / "two.json") + " --out " + q(dir / "b") + " --resume", dir.path(), "ulimit -f 8;");
  INFO(full.out << full.err);
  CHECK(full.code == 3);
  CHECK_THAT(full.err, Contains("append failed") && Contains("the run was not recorded"));
  CHECK(fs::is_empty(dir / "b" / "runs"));
  CHECK(fs::is_empty(dir / "b" / "images"));
  CHECK(test::read_text(dir / "b" / "results.jsonl") == filled);
}

TEST_CASE("profiles that lie are refused before anything is built", "[hostile][profile]") {
  test::ScratchDir dir("hostile2");
  make_profile(dir);
  const json good = read_json(dir / "p.json");
  struct Case {
    std::function<void(json&)> edit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](json& j) {
         j["image"] = {{"width", 65536}, {"height", 65536}};
         j["calibration"][0]["size"] = 1;
       },
       "'calibration[0].time_s' must be an array of 4294967296 numbers"},
      {[](json& j) { j["task_overhead_s"] = -1; }, "'task_overhead_s' must be in 0..1 s, not -1"},
      {[](json& j) { j["task_overhead_s"] = 1e308; }, "'task_overhead_s' must be in 0..1 s, not 1e+308"},
      {[](json& j) { j["calibration"][0]["time_s"][0] = 1e300; },
       "'calibration[0].time_s[0]' must be a number in 0..1e+06"},
      {[](json& j) { j["calibration"][0]["points"][0] = 1e30; },
       "'calibration[0].points[0]' must be a number in 0..9e+18"},
      {[](json& j) { j["format"] = 3; }, "not a parzsweep profile"},
      {[](json& j) { j["source"] = json::array(); }, "'source' must be a string"},
      {[](json& j) { j["measure_s"] = "slow"; }, "'measure_s' must be a number"},
  };
  for (const auto& c : cases) {
    json j = good;
    c.edit(j);
    test::write_text(dir / "bad.json", j.dump());
    const auto start = std::chrono::steady_clock::now();
    const auto r = cli(
        "simulate --profile " + q(dir / "bad.json") + " --policies fifo --threads 2 --out " + q(dir / "s"), dir.path());
    INFO("expected: " << c.message << "\nstderr: " << r.err);
    CHECK(r.code == 1);  // bad input, never exit 4 "internal error"
    CHECK_THAT(r.err, Contains("bad.json: profile: "));
    CHECK_THAT(r.err, Contains(c.message));
    CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(30));  // 13 s and out of memory before
  }
}

TEST_CASE("threads the system refuses are a clear error, and the process ends", "[hostile][threads]") {
  if (PARZ_SANITIZED) {
    test::skip("ulimit -v cannot be combined with the address sanitizer's shadow memory (the default build runs this)");
    return;
  }
  test::ScratchDir dir("hostile2");
  make_profile(dir);
  // 1024 simulated workers fit 4 GB of address space (1 MiB stacks)
  auto r = cli("simulate --profile " + q(dir / "p.json") + " --policies fifo --threads 1024 --out " + q(dir / "a"),
               dir.path(), "ulimit -v 4000000; timeout 120");
  INFO(r.err);
  CHECK(r.code == 0);
  struct Case {
    std::string args, limit, message;
  };
  const std::vector<Case> cases = {
      {"simulate --profile " + q(dir / "p.json") + " --policies fifo --threads 1024 --out " + q(dir / "b"), "600000",
       "simulate (1024 simulated workers): cannot start 1024 threads"},
      {"simulate --profile " + q(dir / "p.json") + " --policies fifo --threads 256 --emulate --out " + q(dir / "c"),
       "600000", "executor (256 threads): cannot start 255 threads"},
      {"render " + q(dir / "scene.json") + " --threads 64 --out " + q(dir / "x.png"), "500000",
       "executor (64 threads): cannot start 63 threads"},
  };
  for (const auto& c : cases) {
    // before: simulate printed "internal error" and never exited; render aborted (exit 134)
    r = cli(c.args, dir.path(), "ulimit -v " + c.limit + "; timeout 120");
    INFO(c.args << "\n" << r.err);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains(c.message) && Contains("ulimit -v " + c.limit + " KiB"));
    check_one_line(r);
  }
}

TEST_CASE("simulate interrupted leaves none of its files", "[hostile][signals]") {
  test::ScratchDir dir("hostile2");
  make_profile(dir);
  // emulated, slowed: the interrupt lands mid-study
  const std::string cmd = "'" + std::string(PARZ_CLI_PATH) + "' simulate --profile " + q(dir / "p.json") +
                          " --profile " + q(dir / "p.json") +
                          " --policies fifo,static,job-sharing --threads 1,2 --emulate --scale 2000 --out " +
                          q(dir / "s");
  const std::string script = "bash -c \"" + cmd +
                             " >/dev/null 2>&1 & pid=\\$!; sleep 1.5; kill -INT \\$pid; wait \\$pid; "
                             "echo \\$? > '" +
                             (dir / "code.txt").string() + "'\"";
  std::system(script.c_str());
  CHECK(std::stoi(test::read_text(dir / "code.txt")) == 130);  // died by SIGINT
  std::vector<std::string> left;
  if (fs::exists(dir / "s"))
    for (const auto& e : fs::directory_iterator(dir / "s")) left.push_back(e.path().filename().string());
  INFO("left in s/: " << left.size());
  CHECK(left.empty());  // frames.jsonl.part and a partial set of run.json files before
}

TEST_CASE("VTI: a zlib header that wraps, trailing data, and lenient attributes are refused", "[hostile][formats]") {
  test::ScratchDir dir("hostile2");
  auto vti = [](const std::string& file_attrs, const std::string& extent, const std::string& array) {
    return "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" " + file_attrs +
           "><ImageData WholeExtent=\"" + extent + "\" Spacing=\"1 1 1\"><Piece Extent=\"" + extent +
           "\"><PointData Scalars=\"s\">" + array + "</PointData></Piece></ImageData></VTKFile>\n";
  };
  auto le64 = [](std::uint64_t v) {
    std::string s(8, '\0');
    for (int i = 0; i < 8; ++i) s[static_cast<std::size_t>(i)] = static_cast<char>(v >> (8 * i));
    return s;
  };
  auto bytes = [](const std::vector<unsigned char>& v) { return std::string(v.begin(), v.end()); };
  // 2x2x2 uint8 = 8 bytes. Three blocks of 2^63 bytes, the last 8: (3 - 1) * 2^63 + 8 wraps
  // to 8 and passed the size check; the first block (1 MB of zeros, deflated) then inflated
  // without limit
  const std::string bomb = bytes(test::gzip(std::vector<unsigned char>(1 << 20, 0)));
  const std::string small = bytes(test::gzip(std::vector<unsigned char>(8, 1)));
  const std::string header =
      le64(3) + le64(std::uint64_t{1} << 63) + le64(8) + le64(bomb.size()) + le64(small.size()) + le64(small.size());
  const std::string zattrs = "byte_order=\"LittleEndian\" header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\"";
  test::write_text(dir / "wrap.vti", vti(zattrs, "0 1 0 1 0 1",
                                         "<DataArray type=\"UInt8\" Name=\"s\" format=\"binary\">" +
                                             analysis::base64(header + bomb + small + small) + "</DataArray>"));
  CHECK_THROWS_WITH(sweep::read_volume(dir / "wrap.vti"),
                    Contains("3 blocks of 9223372036854775808 bytes exceed the 8 bytes"));
  // uncompressed inline data with 60 kB after the array
  const std::string plain = le64(8) + std::string(8, '\1');
  test::write_text(dir / "trail.vti", vti("byte_order=\"LittleEndian\" header_type=\"UInt64\"", "0 1 0 1 0 1",
                                          "<DataArray type=\"UInt8\" Name=\"s\" format=\"binary\">" +
                                              analysis::base64(plain + std::string(60000, '\7')) + "</DataArray>"));
  CHECK_THROWS_WITH(sweep::read_volume(dir / "trail.vti"), Contains("60000 bytes of inline data after the array"));
  test::write_text(dir / "ok.vti", vti("byte_order=\"LittleEndian\" header_type=\"UInt64\"", "0 1 0 1 0 1",
                                       "<DataArray type=\"UInt8\" Name=\"s\" format=\"binary\">" +
                                           analysis::base64(plain) + "</DataArray>"));
  CHECK(sweep::read_volume(dir / "ok.vti").samples.size() == 8);  // the same file without the tail reads
  test::write_text(dir / "order.vti",
                   vti("byte_order=\"Middle\"", "0 1 0 1 0 1",
                       "<DataArray type=\"UInt8\" Name=\"s\" format=\"ascii\">1 2 3 4 5 6 7 8</DataArray>"));
  CHECK_THROWS_WITH(sweep::read_volume(dir / "order.vti"),
                    Contains("byte_order 'Middle' (valid: LittleEndian, BigEndian)"));
  test::write_text(dir / "extent.vti",
                   vti("byte_order=\"LittleEndian\"", "-9223372036854775807 9223372036854775807 0 1 0 1",
                       "<DataArray type=\"UInt8\" Name=\"s\" format=\"ascii\">1</DataArray>"));
  CHECK_THROWS_WITH(sweep::read_volume(dir / "extent.vti"), Contains("outside a 32-bit integer"));
  const std::string appended =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
      "header_type=\"UInt64\"><ImageData WholeExtent=\"0 1 0 1 0 1\" Spacing=\"1 1 1\"><Piece Extent=\"0 1 0 1 0 1\">"
      "<PointData Scalars=\"s\"><DataArray type=\"UInt8\" Name=\"s\" format=\"appended\" offset=\"abc\"/></PointData>"
      "</Piece></ImageData><AppendedData encoding=\"raw\">_" +
      plain + "</AppendedData></VTKFile>\n";
  test::write_text(dir / "offset.vti", appended);
  CHECK_THROWS_WITH(sweep::read_volume(dir / "offset.vti"), Contains("offset: 'abc' is not an integer"));
}

TEST_CASE("NIfTI: scaled samples are checked, trailing bytes refused, libnifti kept quiet", "[hostile][formats]") {
  test::ScratchDir dir("hostile2");
  const fs::path shipped = fs::path(PARZ_SOURCE_DIR) / "tests" / "data" / "formats";
  std::string s = test::read_text(shipped / "nifti1_scaled.nii");
  const float slope = 3e38f;
  std::memcpy(s.data() + 112, &slope, 4);  // scl_slope: the samples times 3e38 are Inf
  test::write_text(dir / "slope.nii", s);
  CHECK_THROWS_WITH(sweep::read_volume(dir / "slope.nii"), Contains("scl_slope 3e+38") && Contains("non-finite"));
  for (const std::string& c : std::vector<std::string>{"info " + q(dir / "slope.nii"),
                                                       "convert " + q(dir / "slope.nii") + " " + q(dir / "o.nrrd")}) {
    const auto r = cli(c, dir.path());
    INFO(c << "\n" << r.err);
    CHECK(r.code == 1);
    check_one_line(r);
  }
  CHECK_FALSE(fs::exists(dir / "o.nrrd"));
  test::write_text(dir / "trail.nii", test::read_text(shipped / "nifti1_uint8.nii") + std::string(100, '\0'));
  CHECK_THROWS_WITH(sweep::read_volume(dir / "trail.nii"), Contains("trailing bytes") && Contains("(100 extra)"));
  // a header libnifti refuses: its own stderr line goes into ours, not beside it
  s = test::read_text(shipped / "nifti1_uint8.nii");
  test::write_text(dir / "cut.nii", s.substr(0, 360));
  const auto r = cli("info " + q(dir / "cut.nii"), dir.path());
  INFO(r.err);
  CHECK(r.code == 1);
  check_one_line(r);
}

TEST_CASE("messages name what is wrong: directories, devices, NaN", "[hostile]") {
  test::ScratchDir dir("hostile2");
  fs::create_directories(dir / "d");
  auto r = cli("convert " + q(dir / "d") + " " + q(dir / "o.nrrd"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("is a directory, not a volume file"));
  r = cli("info /dev/null", dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("/dev/null: not a regular file"));
  make_profile(dir);
  for (const char* j : {"nan", "-1", "2"}) {  // NaN passed the range check and exited 1, the others 2
    r = cli("simulate --profile " + q(dir / "p.json") + " --threads 2 --out " + q(dir / "s") + " --jitter " + j,
            dir.path());
    INFO(j << ": " << r.err);
    CHECK(r.code == 2);
  }
}
