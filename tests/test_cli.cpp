// End-to-end tests of the parzsweep program: outputs against the library's own render,
// run.json's keys and arithmetic, the other commands, and every error with its exit code
// and message, leaving no output file behind.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "parz/policies/builtin.hpp"
#include "parz/sweep/generators.hpp"
#include "parz/sweep/image.hpp"
#include "parz/sweep/volume_io.hpp"
#include "support/kernel_setup.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace parz;
using Catch::Matchers::Contains;
using nlohmann::json;

namespace {

using test::Run;
Run run(const std::string& args, const fs::path& dir) { return test::run_program(PARZ_CLI_PATH, args, dir); }

json small_scene() {
  return {{"volume", {{"generator", "marschner-lobb"}, {"size", {24, 24, 24}}}},
          {"transfer_function", {{"preset", "threshold"}, {"threshold", 0.3}, {"max_opacity", 0.6}}},
          {"camera", {{"azimuth", 30}, {"elevation", 20}}},
          {"image", {{"width", 64}, {"height", 48}}}};
}

std::size_t count_files(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& f : fs::directory_iterator(dir)) ++n;
  return n;
}

}  // namespace

TEST_CASE("render writes PNG, EXR and run.json that agree with the library", "[cli]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  const Run r = run("render '" + (dir / "scene.json").string() +
                        "' --policy timestamp-resplit:quantum_ms=0.01,min_rows=1 " + "--threads 3 --tiles 5x4 --out '" +
                        (dir / "a.exr").string() + "' --report '" + (dir / "run.json").string() + "'",
                    dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Contains("bit-identical"));
  auto k = test::make_kernel(small_scene());
  const sweep::Image lib = k->render_whole();
  CHECK(sweep::compare(lib, sweep::read_image(dir / "a.exr")).bitwise_equal);
  REQUIRE(run("render '" + (dir / "scene.json").string() + "' --threads 2 --out '" + (dir / "a.png").string() + "'",
              dir.path())
              .code == 0);
  // the PNG is RGB over image.background (black here), i.e. the premultiplied colour, opaque
  const sweep::Image png = sweep::read_image(dir / "a.png");
  for (std::size_t i = 0; i < lib.rgba.size(); ++i)
    REQUIRE(std::lround(png.rgba[i] * 255.0f) == (i % 4 == 3 ? 255 : sweep::quantize8(lib.rgba[i])));

  std::ifstream in(dir / "run.json");
  const json j = json::parse(in);
  for (const char* key : {"policy", "params", "threads", "tiles", "image", "frame_s", "prepare_s", "makespan_s",
                          "work_s", "lower_bound_s", "efficiency", "makespan_over_lb", "imbalance_max_over_mean",
                          "workers", "tasks", "counters", "error"})
    CHECK(j.contains(key));
  CHECK(j["policy"] == "timestamp-resplit");
  CHECK_THAT(j["params"].get<std::string>(), Contains("min_rows=1") && Contains("quantum_ms=0.01"));
  CHECK(j["threads"] == 3);
  CHECK(j["tiles"] == "5x4");
  CHECK(j["image"]["width"] == 64);
  CHECK(j["error"]["identical"] == true);
  // the arithmetic of the definitions
  double work = 0, longest = 0;
  std::vector<int> cover(64 * 48, 0);
  std::vector<double> busy(3, 0);
  for (const auto& t : j["tasks"]) {
    const double d = t["end_s"].get<double>() - t["start_s"].get<double>();
    work += d;
    longest = std::max(longest, d);
    busy[t["worker"].get<std::size_t>()] += d;
    const auto& rc = t["rect"];
    for (int y = rc[1]; y < rc[3].get<int>(); ++y)
      for (int x = rc[0]; x < rc[2].get<int>(); ++x) cover[static_cast<std::size_t>(y) * 64 + x]++;
  }
  for (int c : cover) REQUIRE(c == 1);  // tasks cover the image exactly once
  const double makespan = j["makespan_s"], lb = j["lower_bound_s"];
  CHECK(j["work_s"].get<double>() == Approx(work).epsilon(1e-9));
  CHECK(lb == Approx(std::max(work / 3, longest)).epsilon(1e-9));
  CHECK(j["efficiency"].get<double>() == Approx(work / (3 * makespan)).epsilon(1e-9));
  CHECK(j["makespan_over_lb"].get<double>() == Approx(makespan / lb).epsilon(1e-9));
  const double mean = work / 3, max_busy = *std::max_element(busy.begin(), busy.end());
  CHECK(j["imbalance_max_over_mean"].get<double>() == Approx(max_busy / mean).epsilon(1e-9));
  CHECK(j["frame_s"].get<double>() >= makespan);
  CHECK(j["frame_s"].get<double>() >= j["prepare_s"].get<double>());
  REQUIRE(j["workers"].size() == 3);
  for (std::size_t w = 0; w < 3; ++w) CHECK(j["workers"][w]["busy_s"].get<double>() == Approx(busy[w]).epsilon(1e-9));
  std::uint64_t points = 0;
  for (const auto& t : j["tasks"]) points += t["counters"]["points"].get<std::uint64_t>();
  CHECK(j["counters"]["points"].get<std::uint64_t>() == points);
}

TEST_CASE("render --repeat reports each frame, min and median", "[cli]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  REQUIRE(run("render '" + (dir / "scene.json").string() + "' --repeat 3 --no-check --set image.width=32 --report '" +
                  (dir / "r.json").string() + "'",
              dir.path())
              .code == 0);
  std::ifstream in(dir / "r.json");
  const json j = json::parse(in);
  REQUIRE(j["frames"].size() == 3);
  CHECK(j["frame_s_min"].get<double>() <= j["frame_s_median"].get<double>());
  CHECK(j["image"]["width"] == 32);
  CHECK_FALSE(j.contains("error"));
}

TEST_CASE("render --reference reports the colour error against an image, and refuses a bad one before rendering",
          "[cli]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  const std::string scene = (dir / "scene.json").string();
  REQUIRE(run("render '" + scene + "' --no-check --out '" + (dir / "a.exr").string() + "'", dir.path()).code == 0);
  // itself: exactly no error; with samples inside each segment: some, and below the 8-bit step
  for (const auto& [extra, zero] :
       {std::pair{std::string(), true}, std::pair{std::string(" --set render.segment_samples=4"), false}}) {
    const Run r = run("render '" + scene + "' --no-check" + extra + " --reference '" + (dir / "a.exr").string() +
                          "' --report '" + (dir / "r.json").string() + "'",
                      dir.path());
    INFO(r.out << r.err);
    REQUIRE(r.code == 0);
    CHECK_THAT(r.out, Contains("a.exr: rmse"));
    const json e = json::parse(std::ifstream(dir / "r.json"))["error_vs_reference"];
    CHECK(e["channels"] == "rgb");
    if (zero) {
      CHECK(e["rmse"].get<double>() == 0);
      CHECK(e["max_abs"].get<double>() == 0);
    } else {
      CHECK(e["rmse"].get<double>() > 0);
      CHECK(e["rmse"].get<double>() < 1.0 / 255);
    }
  }
  const Run size = run("render '" + scene + "' --set image.width=20 --reference '" + (dir / "a.exr").string() +
                           "' --report '" + (dir / "bad.json").string() + "'",
                       dir.path());
  CHECK(size.code == 1);
  CHECK_THAT(size.err, Contains("a.exr: image is") && Contains("the render is 20x"));
  CHECK_FALSE(fs::exists(dir / "bad.json"));
  const Run missing = run("render '" + scene + "' --reference '" + (dir / "none.exr").string() + "'", dir.path());
  INFO(missing.err);
  CHECK(missing.code == 1);
  CHECK_THAT(missing.err, Contains("none.exr: cannot read image"));
}

TEST_CASE("docs/policies.md holds the table `policies --markdown` prints from the registry", "[cli]") {
  test::ScratchDir dir("cli");
  const Run p = run("policies --markdown", dir.path());
  REQUIRE(p.code == 0);
  // a row per policy, its traits typed: the table is generated, never written by hand
  for (const auto& info : policies::builtin_registry().all()) {
    INFO(info.name);
    const std::string row = "| `" + info.name + "`";
    REQUIRE(p.out.find(row) != std::string::npos);
    const std::string line = p.out.substr(p.out.find(row), p.out.find('\n', p.out.find(row)) - p.out.find(row));
    CHECK_THAT(line, Contains(std::string(" | ") + (info.traits.bands ? "yes" : "no") + " | "));
  }
  const std::string doc = test::read_text(std::string(PARZ_SOURCE_DIR) + "/docs/policies.md");
  INFO("regenerate the table: build/default/apps/parzsweep policies --markdown, into docs/policies.md");
  CHECK(doc.find(p.out) != std::string::npos);
}

TEST_CASE("policies, info and demo", "[cli]") {
  test::ScratchDir dir("cli");
  const Run p = run("policies", dir.path());
  REQUIRE(p.code == 0);
  const auto names = policies::builtin_registry().names();
  for (const auto& name : names) CHECK_THAT(p.out, Contains(name));
  for (const char* text : {"quantum_ms=2", "min_rows=4", "(default)"}) CHECK_THAT(p.out, Contains(text));

  std::vector<unsigned char> bytes(3 * 4 * 5, 7);
  bytes[11] = 200;
  test::write_bytes(dir / "v_3x4x5_uint8.raw", bytes);
  const Run i = run("info '" + (dir / "v_3x4x5_uint8.raw").string() + "'", dir.path());
  REQUIRE(i.code == 0);
  CHECK_THAT(i.out,
             Contains("dims      3 x 4 x 5 (60 samples)") && Contains("range     [7, 200]") && Contains("uint8"));

  const Run d = run("demo --out '" + (dir / "demo").string() +
                        "' --set image.width=40 --set image.height=32 --set volume.size=[20,20,20]",
                    dir.path());
  INFO(d.out << d.err);
  REQUIRE(d.code == 0);
  for (const auto& name : names) CHECK_THAT(d.out, Contains(name));
  CHECK_THAT(d.out, Contains("makespan/LB") && Contains("bit-identical"));
  CHECK_FALSE(Catch::contains(d.out, " NO"));
  CHECK(fs::exists(dir / "demo" / "serial.png"));
  CHECK(fs::exists(dir / "demo" / "report.html"));
  CHECK(fs::exists(dir / "demo" / "profile.json"));
  const std::size_t n_pol = policies::builtin_registry().names().size();   // a new policy changes no test
  CHECK(count_files(dir / "demo") == 1 + n_pol * 2 * 2 + 3);               // images, report.html, profile.json, runs/
  CHECK(count_files(dir / "demo" / "runs") == n_pol * 2 * 2 + n_pol * 7);  // real runs and simulated P = 4..256
  CHECK_THAT(d.out, Contains("P=256") && Contains("report.html"));
  // the simulated table ranks against the common bound, which no run beats
  CHECK_THAT(d.out, Contains("(mksp/CB)") && Contains("closest to the common bound"));
  int simulated = 0;
  for (const auto& e : fs::directory_iterator(dir / "demo" / "runs")) {
    if (e.path().filename().string().find("-sim-") == std::string::npos) continue;
    const json r = json::parse(test::read_text(e.path()));
    INFO(e.path().filename().string());
    CHECK(r["makespan_over_common_bound"].get<double>() >= 1 - 1e-9);
    CHECK(r["common_bound_s"].get<double>() >=
          r["tiling_work_s"].get<double>() / r["threads"].get<double>() * (1 - 1e-12));
    ++simulated;
  }
  CHECK(simulated == static_cast<int>(n_pol) * 7);
  // a failed demo leaves no directory it created
  const Run bad = run("demo --out '" + (dir / "demo2").string() + "' --set volume.size=5", dir.path());
  CHECK(bad.code == 1);
  CHECK_FALSE(fs::exists(dir / "demo2"));

  for (const char* help : {"--help", "render --help", "demo --help", "info --help", "convert --help", "policies --help",
                           "strategies --help", "profile --help", "simulate --help", "report --help", "sweep --help"}) {
    const Run h = run(help, dir.path());
    INFO(help);
    CHECK(h.code == 0);
    CHECK_THAT(h.out, Contains("Usage") && Contains("Examples:\n  parzsweep ") && Contains("Exit codes"));
  }
  CHECK_THAT(run("render --help", dir.path()).out, Contains("--threads INT:INT in [1 - 1024]="));  // defaults shown
  const Run v = run("--version", dir.path());
  CHECK(v.code == 0);
  CHECK(v.out.rfind("parzsweep ", 0) == 0);
  CHECK(v.err.empty());
  // integer parameter ranges as integers ("1..1048576", not "1..1.04858e+06")
  const Run pl = run("policies", dir.path());
  CHECK_THAT(pl.out, Contains("grain=1 (integer, 1..1048576)"));
  std::istringstream pls(pl.out);
  for (std::string line; std::getline(pls, line);)
    if (line.find("(integer, ") != std::string::npos) CHECK(line.find("e+") == std::string::npos);
  CHECK_THAT(run("render --help", dir.path()).out,
             Contains("--policy") && Contains("--tile-size") && Contains("Exit codes"));
}

TEST_CASE("images go through a plugin loaded on the first image: other commands never load it", "[cli][errors]") {
  // OpenImageIO lives in parz_image_oiio.so (sweep/src/image.cpp): a command that touches no
  // image runs without it, and one that writes an image fails before its frame, naming what
  // it tried, when the plugin cannot be loaded.
  test::ScratchDir dir("cli-plugin");
  const std::string missing = (dir / "no-such-plugin.so").string();
  const std::string env = "PARZ_IMAGE_PLUGIN='" + missing + "'";
  const Run p = test::run_program(PARZ_CLI_PATH, "policies", dir.path(), env);
  CHECK(p.code == 0);
  CHECK_THAT(p.out, Contains("work-stealing"));
  test::write_text(dir / "s.json", small_scene().dump());
  const Run r = test::run_program(PARZ_CLI_PATH,
                                  "render '" + (dir / "s.json").string() + "' --out '" + (dir / "x.png").string() + "'",
                                  dir.path(), env);
  INFO(r.out << r.err);
  CHECK(r.code == 4);
  CHECK_THAT(r.err, Contains(missing) && Contains("PARZ_IMAGE_PLUGIN") && Contains("parz_image_oiio"));
  CHECK_FALSE(Catch::contains(r.out, "frame"));  // refused before rendering
  CHECK(count_files(dir.path()) == 1);           // s.json only: nothing half-written
  const Run ok = run("render '" + (dir / "s.json").string() + "' --out '" + (dir / "x.png").string() + "'", dir.path());
  CHECK(ok.code == 0);
  CHECK(fs::file_size(dir / "x.png") > 0);
}

TEST_CASE("simulate --cost-image: a per-pixel seconds image, every policy, the same outputs", "[cli]") {
  test::ScratchDir dir("cli_cost");
  sweep::Image img(4, 4);  // 2x2 tiles costing 4, 1, 1 and 1 ms (the first channel, seconds per pixel)
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x)
      img.rgba[(static_cast<std::size_t>(y) * 4 + x) * 4] = (x < 2 && y < 2 ? 4e-3f : 1e-3f) / 4;
  sweep::write_image(img, dir / "costs.exr");
  const Run r = run("simulate --cost-image '" + (dir / "costs.exr").string() +
                        "' --task-cost-us 500 --policies fifo,static --threads 2 --tiles 2x2 --out '" +
                        (dir / "s").string() + "'",
                    dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  const json fifo = json::parse(std::ifstream(dir / "s" / "fifo-2t.json"));
  CHECK(fifo["makespan_s"].get<double>() == Approx(4.5e-3).epsilon(1e-6));  // float pixels: 1e-6
  CHECK(json::parse(std::ifstream(dir / "s" / "static-2t.json"))["makespan_s"].get<double>() ==
        Approx(6e-3).epsilon(1e-6));
  CHECK(fifo["model"]["kind"] == "additive");
  CHECK(fifo["scene"].get<std::string>().find("costs.exr") != std::string::npos);
  // bad input: a scene and a cost image; the per-task cost without one; a missing image
  CHECK(run("simulate '" + (dir / "costs.exr").string() + "' --cost-image '" + (dir / "costs.exr").string() +
                "' --out '" + (dir / "x").string() + "'",
            dir.path())
            .code == 2);
  CHECK(run("simulate --profile p.json --task-cost-us 3 --out '" + (dir / "x").string() + "'", dir.path()).code == 2);
  const Run missing = run(
      "simulate --cost-image '" + (dir / "none.exr").string() + "' --out '" + (dir / "x").string() + "'", dir.path());
  CHECK(missing.code == 1);
  CHECK_THAT(missing.err, Contains("none.exr: cannot read image"));
  CHECK_FALSE(fs::exists(dir / "x"));
}

namespace {
/// A .npy file of version 1.0: magic, header length, `header` padded to 64 bytes, `data`.
std::string npy_file(const std::string& header, const std::string& data, char version = 1) {
  std::string h = header;
  h.append((64 - (10 + h.size() + 1) % 64) % 64, ' ');
  h += '\n';
  std::string out = std::string("\x93NUMPY", 6) + version + '\0' + static_cast<char>(h.size() & 0xff) +
                    static_cast<char>(h.size() >> 8) + h;
  return out + data;
}
}  // namespace

TEST_CASE("render --cost-image writes what simulate --cost-image reads: the frame's task times, pixel by pixel",
          "[cli]") {
  test::ScratchDir dir("cli_cost_render");
  test::write_text(dir / "scene.json", small_scene().dump());
  for (const std::string ext : {".npy", ".exr"}) {
    INFO(ext);
    const std::string costs = (dir / ("c" + ext)).string(), report = (dir / ("r" + ext + ".json")).string();
    const Run r =
        run("render '" + (dir / "scene.json").string() + "' --threads 2 --tiles 4x4 --policy fifo --cost-image '" +
                costs + "' --report '" + report + "'",
            dir.path());
    INFO(r.out << r.err);
    REQUIRE(r.code == 0);
    const json rj = json::parse(std::ifstream(report));
    double tasks_s = 0;
    for (const auto& t : rj["tasks"]) tasks_s += t["end_s"].get<double>() - t["start_s"].get<double>();
    REQUIRE(tasks_s > 0);
    CHECK(rj["cost_image"]["total_s"].get<double>() == Approx(tasks_s).epsilon(1e-9));
    // simulated on one worker over the frame's own tiles, with no per-task cost: each task is
    // priced at its measured time, so the makespan is their sum (EXR: float32 pixels, 1e-5)
    const Run s =
        run("simulate --cost-image '" + costs + "' --task-cost-us 0 --policies fifo --threads 1 --tiles 4x4 --out '" +
                (dir / ("s" + ext)).string() + "'",
            dir.path());
    INFO(s.out << s.err);
    REQUIRE(s.code == 0);
    const json sj = json::parse(std::ifstream(dir / ("s" + ext) / "fifo-1t.json"));
    CHECK(sj["makespan_s"].get<double>() == Approx(tasks_s).epsilon(ext == ".npy" ? 1e-9 : 1e-5));
  }
  // an output the cost image cannot be: refused before the frame, nothing written
  const Run png =
      run("render '" + (dir / "scene.json").string() + "' --cost-image '" + (dir / "c.png").string() + "'", dir.path());
  CHECK(png.code == 3);
  CHECK_THAT(png.err, Contains("c.png: unsupported extension '.png' (valid: .npy, .exr)"));
  CHECK_FALSE(Catch::contains(png.out, "frame"));
  // .npy files that are not a cost image: exit 1 naming the file and the fault
  const std::string f8 = std::string(8 * 4, '\0');
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"hello, world", "not a .npy file"},
      {npy_file("{'descr': '<i4', 'fortran_order': False, 'shape': (2, 2), }", std::string(16, '\0')),
       "npy dtype '<i4'"},
      {npy_file("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2, 1), }", f8), "3 dimensions"},
      {npy_file("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }", f8.substr(0, 20)),
       "npy data of 20 bytes, expected 32"},
      {npy_file("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }", f8, 9), "npy version 9"},
      {npy_file("{'descr': '<f8', 'shape': (2, 2), }", f8), "no 'fortran_order'"},
      {npy_file("{'descr': '<f8', 'fortran_order': False, 'shape': (0, 2), }", ""), "is not 1..65536 a side"},
      {npy_file("{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999, 2), }", ""),
       "absurdly large"},
      {std::string("\x93NUMPY\x01\x00\xff\xff{", 11), "truncated npy header"},
  };
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const fs::path f = dir / ("bad" + std::to_string(i) + ".npy");
    test::write_text(f, bad[i].first);
    const Run b = run("simulate --cost-image '" + f.string() + "' --out '" + (dir / "x").string() + "'", dir.path());
    INFO(i << ": " << b.err);
    CHECK(b.code == 1);
    CHECK_THAT(b.err, Contains(f.filename().string() + ": ") && Contains(bad[i].second));
  }
  CHECK_FALSE(fs::exists(dir / "x"));
}

TEST_CASE("render VOLUME renders the scene `scene VOLUME` prints, bit for bit", "[cli]") {
  test::ScratchDir dir("cli_volume");
  sweep::write_nrrd(sweep::marschner_lobb({24, 24, 24}), dir / "ml.nhdr");
  const std::string vol = (dir / "ml.nhdr").string();
  const Run direct = run("render '" + vol + "' --threads 2 --set image.width=64 --set image.height=48 --out '" +
                             (dir / "a.exr").string() + "'",
                         dir.path());
  INFO(direct.out << direct.err);
  REQUIRE(direct.code == 0);
  CHECK_THAT(direct.out, Contains("scene for " + vol) && Contains("\"threshold\":") && Contains("bit-identical"));
  const Run printed = run("scene '" + vol + "' --out '" + (dir / "s.json").string() + "'", dir.path());
  REQUIRE(printed.code == 0);
  const json scene = json::parse(std::ifstream(dir / "s.json"));
  CHECK(scene["volume"]["path"] == fs::absolute(vol).lexically_normal().string());
  REQUIRE(run("render '" + (dir / "s.json").string() +
                  "' --threads 1 --set image.width=64 --set image.height=48 --out '" + (dir / "b.exr").string() + "'",
              dir.path())
              .code == 0);
  CHECK(sweep::compare(sweep::read_image(dir / "a.exr"), sweep::read_image(dir / "b.exr")).bitwise_equal);
  // to stdout, the same scene
  const Run out = run("scene '" + vol + "'", dir.path());
  CHECK(json::parse(out.out) == scene);
  // not a volume, or no such file
  const Run notvol = run("scene '" + (dir / "s.json").string() + "'", dir.path());
  CHECK(notvol.code == 2);
  CHECK_THAT(notvol.err, Contains("is not a volume file"));
  const Run missing = run("render '" + (dir / "none.nhdr").string() + "'", dir.path());
  CHECK(missing.code == 1);
  CHECK_THAT(missing.err, Contains("none.nhdr"));
}

TEST_CASE("profile, simulate and report: files, keys and agreement with the library", "[cli]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  const std::string scene = (dir / "scene.json").string();
  const Run p =
      run("profile '" + scene + "' --repeat 1 --validate --out '" + (dir / "p.json").string() + "'", dir.path());
  INFO(p.out << p.err);
  REQUIRE(p.code == 0);
  CHECK_THAT(p.out, Contains("per point ns") && Contains("8x8 bands of 4 rows") && Contains("work median"));
  const json prof = json::parse(std::ifstream(dir / "p.json"));
  CHECK(prof["format"] == "parzsweep-profile");
  CHECK(prof["calibration"].size() == 3);
  CHECK(prof["validation"].size() == 8);

  const Run s = run("simulate --profile '" + (dir / "p.json").string() + "' --threads 1,3,64 --tiles 4x4 --out '" +
                        (dir / "sim").string() + "'",
                    dir.path());
  INFO(s.out << s.err);
  REQUIRE(s.code == 0);
  CHECK(count_files(dir / "sim") == policies::builtin_registry().names().size() * 3);
  // a simulated run.json has the real one's frame keys, with mode "simulated"
  const Run r =
      run("render '" + scene + "' --threads 2 --tiles 4x4 --report '" + (dir / "real.json").string() + "'", dir.path());
  REQUIRE(r.code == 0);
  const json real = json::parse(std::ifstream(dir / "real.json"));
  const json sim = json::parse(std::ifstream(dir / "sim" / "fifo-3t.json"));
  CHECK(real["mode"] == "real");
  CHECK(sim["mode"] == "simulated");
  // the policy's set-up, filled by the executor: a real frame's is part of its prepare_s
  CHECK(real["setup_host_s"].get<double>() >= 0);
  CHECK(real["setup_host_s"].get<double>() <= real["prepare_s"].get<double>());
  // and its other end: after the workers, within the frame
  CHECK(real["teardown_host_s"].get<double>() >= 0);
  CHECK(real["teardown_host_s"].get<double>() + real["prepare_s"].get<double>() <=
        real["frame_s"].get<double>() * (1 + 1e-9));
  for (const auto& [key, value] : real.items()) {
    if (key == "load_s" || key == "classify_s" || key == "active_cells" || key == "error") continue;  // the scene's own
    INFO("key " << key);
    CHECK(sim.contains(key));
  }
  CHECK(sim["threads"] == 3);
  CHECK(sim["tasks"].size() == 16);

  // a sequence of profiles (two views, as of a camera orbit), played twice on one policy object
  const Run p2 =
      run("profile '" + scene + "' --set camera.azimuth=80 --repeat 1 --out '" + (dir / "p80.json").string() + "'",
          dir.path());
  REQUIRE(p2.code == 0);
  const Run q = run("simulate --profile '" + (dir / "p.json").string() + "' --profile '" + (dir / "p80.json").string() +
                        "' --frames 2 --policies fifo,previous-frame --threads 2,8 --tiles 4x4 --out '" +
                        (dir / "seq").string() + "'",
                    dir.path());
  INFO(q.out << q.err);
  REQUIRE(q.code == 0);
  CHECK_THAT(q.out, Contains("2 frames in sequence, played 2 times"));
  CHECK(count_files(dir / "seq") == 2 * 2 + 1);  // the last frame's run.json per case, and frames.jsonl
  std::ifstream frames(dir / "seq" / "frames.jsonl");
  std::vector<json> lines;
  for (std::string line; std::getline(frames, line);) lines.push_back(json::parse(line));
  REQUIRE(lines.size() == 2 * 2 * 2);  // policies x P x frames of the last lap
  for (const auto& l : lines) {
    CHECK(l["bound_s"].get<double>() > 0);
    CHECK(l["makespan_s"].get<double>() >= l["lower_bound_s"].get<double>() * (1 - 1e-9));
    CHECK(l["makespan_over_bound"].get<double>() == Approx(l["makespan_s"].get<double>() / l["bound_s"].get<double>()));
    CHECK_THAT(l["profile"].get<std::string>(), Contains(l["frame"] == 0 ? "p.json" : "p80.json"));
  }
  // the rank level: strategies x R ranks x T threads, one run.json each with per-rank records
  const Run rk = run("simulate --profile '" + (dir / "p.json").string() +
                         "' --ranks 1,3 --threads 2 --policies fifo --distribute static --distribute dynamic:batch=2 "
                         "--tiles 4x4 --out '" +
                         (dir / "ranks").string() + "'",
                     dir.path());
  INFO(rk.out << rk.err);
  REQUIRE(rk.code == 0);
  CHECK_THAT(rk.out, Contains("dynamic:batch=2"));
  CHECK(count_files(dir / "ranks") == 2 * 2);
  const json r3 = json::parse(std::ifstream(dir / "ranks" / "dynamic_batch_2-fifo-3r2t.json"));
  CHECK(r3["ranks"] == 3);
  CHECK(r3["threads"] == 6);
  CHECK(r3["per_rank"].size() == 3);
  CHECK(r3["messages"]["count"].get<int>() > 4);
  CHECK(r3["tasks"].size() == 16);
  CHECK(run("simulate --profile '" + (dir / "p.json").string() + "' --distribute static --out '" +
                (dir / "bad").string() + "'",
            dir.path())
            .code == 2);  // --distribute needs --ranks
  const Run bad =
      run("profile '" + scene + "' --set image.width=40 --repeat 1 --out '" + (dir / "p40.json").string() + "'",
          dir.path());
  REQUIRE(bad.code == 0);
  const Run mixed = run("simulate --profile '" + (dir / "p.json").string() + "' --profile '" +
                            (dir / "p40.json").string() + "' --out '" + (dir / "mixed").string() + "'",
                        dir.path());
  CHECK(mixed.code == 1);
  CHECK_THAT(mixed.err, Contains("p40.json: image is 40x"));

  // several runs per case with jitter: the median run recorded, every run's makespan beside it
  const Run j = run("simulate --profile '" + (dir / "p.json").string() +
                        "' --policies timestamp-resplit --threads 8 --tiles 4x4 --jitter 0.05 --runs 5 --out '" +
                        (dir / "jit").string() + "'",
                    dir.path());
  INFO(j.out << j.err);
  REQUIRE(j.code == 0);
  CHECK_THAT(j.out, Contains("each case run 5 times (seeds 1..5)") && Contains("runs min..max ms"));
  const json jr =
      json::parse(std::ifstream(dir / "jit" / "timestamp-resplit_band_rows_4_min_rows_4_quantum_ms_2_ways_0-8t.json"));
  REQUIRE(jr["runs_makespan_s"].size() == 5);
  std::vector<double> ms;
  for (const auto& v : jr["runs_makespan_s"]) ms.push_back(v.get<double>());
  std::sort(ms.begin(), ms.end());
  CHECK(jr["makespan_s"].get<double>() == ms[2]);
  CHECK(jr["jitter"] == 0.05);
  CHECK(ms.front() < ms.back());  // the noise moved the makespan
  const Run jrep =
      run("report '" + (dir / "jit").string() + "' --out '" + (dir / "jit.html").string() + "'", dir.path());
  REQUIRE(jrep.code == 0);
  std::ifstream jhtml(dir / "jit.html");
  const std::string jpage((std::istreambuf_iterator<char>(jhtml)), std::istreambuf_iterator<char>());
  CHECK_THAT(jpage, Contains("<th>set-up ms</th>") && Contains("<th>wrap-up ms</th>") &&
                        Contains("<th>runs: min..max ms</th>") && Contains("<td>5: "));
  CHECK(run("simulate --profile '" + (dir / "p.json").string() + "' --emulate --jitter 0.01 --threads 2 --out '" +
                (dir / "bad").string() + "'",
            dir.path())
            .code == 2);  // the emulation has the host's own noise
  CHECK(run("simulate --profile '" + (dir / "p.json").string() + "' --profile '" + (dir / "p80.json").string() +
                "' --runs 3 --threads 2 --out '" + (dir / "bad").string() + "'",
            dir.path())
            .code == 2);

  const Run e = run("simulate --profile '" + (dir / "p.json").string() +
                        "' --policies fifo,work-stealing:grain=2 --threads 2,4 --emulate --scale 2 --out '" +
                        (dir / "emu").string() + "'",
                    dir.path());
  INFO(e.out << e.err);
  REQUIRE(e.code == 0);
  CHECK(count_files(dir / "emu") == 2 * 2);
  CHECK(json::parse(std::ifstream(dir / "emu" / "work-stealing_grain_2-4t.json"))["mode"] == "emulated");

  const Run rep = run("report '" + (dir / "sim").string() + "' '" + (dir / "real.json").string() + "' --out '" +
                          (dir / "r.html").string() + "' --trace '" + (dir / "t.json").string() + "'",
                      dir.path());
  INFO(rep.out << rep.err);
  REQUIRE(rep.code == 0);
  CHECK_THAT(rep.out, Contains(std::to_string(policies::builtin_registry().names().size() * 3 + 1) + " runs"));
  std::ifstream html(dir / "r.html");
  std::stringstream ss;
  ss << html.rdbuf();
  CHECK_THAT(ss.str(),
             Contains("class=\"gantt\"") && Contains("class=\"heatmap\"") && Contains("class=\"curves speedup\""));
  const json trace = json::parse(std::ifstream(dir / "t.json"));
  CHECK(trace["traceEvents"].is_array());
}

TEST_CASE("a profile whose model misses its goal is refused by simulate and sweep unless accepted", "[cli]") {
  test::ScratchDir dir("cli_trust");
  test::write_text(dir / "scene.json", small_scene().dump());
  REQUIRE(run("profile '" + (dir / "scene.json").string() + "' --repeat 1 --out '" + (dir / "p.json").string() + "'",
              dir.path())
              .code == 0);
  json prof = json::parse(std::ifstream(dir / "p.json"));
  REQUIRE(prof["probes"]["time_s"].size() > 0);
  CHECK(prof["model"]["candidates"].size() >= 1);
  // every held-out probe 3 times what was measured: no candidate comes within 66%
  for (auto& t : prof["probes"]["time_s"]) t = 3 * t.get<double>();
  test::write_text(dir / "bad.json", prof.dump());
  // the tests' environment accepts the model's error (tests/CMakeLists.txt); not here
  struct Unset {
    std::string old;
    bool had;
    Unset() : had(std::getenv("PARZSWEEP_ACCEPT_MODEL_ERROR") != nullptr) {
      if (had) old = std::getenv("PARZSWEEP_ACCEPT_MODEL_ERROR");
      unsetenv("PARZSWEEP_ACCEPT_MODEL_ERROR");
    }
    ~Unset() {
      if (had) setenv("PARZSWEEP_ACCEPT_MODEL_ERROR", old.c_str(), 1);
    }
  } unset;
  const std::string sim =
      "simulate --profile '" + (dir / "bad.json").string() + "' --policies fifo --threads 2 --tiles 4x4 --out '";
  const Run refused = run(sim + (dir / "s").string() + "'", dir.path());
  INFO(refused.out << refused.err);
  CHECK(refused.code == 1);
  CHECK_THAT(refused.err, Contains("bad.json") && Contains("held-out probes") && Contains("--accept-model-error"));
  CHECK_FALSE(fs::exists(dir / "s"));  // refused before anything is written
  const Run accepted = run(sim + (dir / "s").string() + "' --accept-model-error", dir.path());
  INFO(accepted.out << accepted.err);
  REQUIRE(accepted.code == 0);
  CHECK_THAT(accepted.err, Contains("warning") && Contains("model error accepted"));
  const json rec = json::parse(std::ifstream(dir / "s" / "fifo-2t.json"));
  CHECK(rec["model"]["kind"].is_string());
  CHECK(rec["model"]["probe_score"].get<double>() > 1);
  CHECK(rec["model"]["probes"].size() == 3);  // whole tiles, 1-row and 4-row bands
  // a simulated sweep on that profile: refused by the spec's check, unless it accepts
  json spec = {{"scenes", {{{"file", "scene.json"}, {"profile", "bad.json"}}}},
               {"policies", {"fifo"}},
               {"threads", {2}},
               {"tiles", {"4x4"}},
               {"mode", "simulated"}};
  test::write_text(dir / "spec.json", spec.dump());
  const Run sw = run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "sw").string() + "'", dir.path());
  INFO(sw.out << sw.err);
  CHECK(sw.code == 1);
  CHECK_THAT(sw.err, Contains("scenes[0].profile") && Contains("accept_model_error"));
  spec["accept_model_error"] = true;
  test::write_text(dir / "spec.json", spec.dump());
  CHECK(run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "sw2").string() + "'", dir.path()).code ==
        0);
}

TEST_CASE("every error is one clear line, a documented exit code and no file left behind", "[cli][errors]") {
  test::ScratchDir dir("cli");
  const std::string scene = (dir / "scene.json").string();
  test::write_text(dir / "scene.json", small_scene().dump());
  const std::string out =
      " --out '" + (dir / "out" / "x.png").string() + "' --report '" + (dir / "out" / "r.json").string() + "'";
  fs::create_directories(dir / "out");
  struct Case {
    std::string args;
    int code;
    std::string message;
  };
  json bad_key = small_scene();
  bad_key["camera"]["azimut"] = 3;
  test::write_text(dir / "bad_key.json", bad_key.dump());
  test::write_text(dir / "malformed.json", "{\"volume\": ");
  json missing_volume = small_scene();
  missing_volume["volume"] = {{"path", "nowhere_4x4x4_uint8.raw"}};
  test::write_text(dir / "missing_volume.json", missing_volume.dump());
  test::write_bytes(dir / "short_4x4x4_uint8.raw", std::vector<unsigned char>(10, 1));
  json short_volume = small_scene();
  short_volume["volume"] = {{"path", "short_4x4x4_uint8.raw"}};
  test::write_text(dir / "short_volume.json", short_volume.dump());
  const std::vector<Case> cases = {
      {"frobnicate", 2, "unknown command 'frobnicate' (valid: render, policies, strategies, info, convert, demo"},
      {"simulate '" + scene + "' --policies fifo,nope --out '" + (dir / "out" / "s").string() + "'", 2,
       "unknown policy 'nope'"},
      {"simulate '" + scene + "' --policies timestamp-resplit:quantm_ms=5 --out '" + (dir / "out" / "s").string() + "'",
       2, "unknown parameter 'quantm_ms'"},
      {"simulate '" + scene + "' --threads 1,0 --out '" + (dir / "out" / "s").string() + "'", 2,
       "--threads: '0' is not a count in 1..1024"},
      {"simulate --out '" + (dir / "out" / "s").string() + "'", 2,
       "give one of SCENE, --profile PROFILE.json or --cost-image IMAGE"},
      {"simulate --profile '" + (dir / "malformed.json").string() + "' --out '" + (dir / "out" / "s").string() + "'", 1,
       "malformed JSON"},
      {"simulate --profile '" + scene + "' --out '" + (dir / "out" / "s").string() + "'", 1, "not a parzsweep profile"},
      {"simulate '" + scene + "' --emulate --threads 300 --out '" + (dir / "out" / "s").string() + "'", 1,
       "at most 256"},
      {"report '" + scene + "' --out '" + (dir / "out" / "r.html").string() + "'", 1, "not a run.json"},
      {"report '" + scene + "'", 2, "give --out report.html"},
      {"render '" + scene + "' --colour red" + out, 2, "--colour"},
      {"render '" + scene + "' --policy fifoo" + out, 2, "unknown policy 'fifoo' (valid: static, fifo"},
      {"render '" + scene + "' --policy job-sharing:rows=3" + out, 2,
       "unknown parameter 'rows' (valid: band_rows, min_rows)"},
      {"render '" + scene + "' --policy job-sharing:min_rows=0" + out, 2, "out of range"},
      {"render '" + scene + "' --tiles 4by4" + out, 2, "'4by4' is not of the form AxB"},
      {"render '" + scene + "' --threads 0" + out, 2, "--threads"},
      {"render '" + (dir / "none.json").string() + "'" + out, 1, "cannot open scene file"},
      {"render '" + (dir / "malformed.json").string() + "'" + out, 1, "malformed JSON"},
      {"render '" + (dir / "bad_key.json").string() + "'" + out, 1, "camera.azimut: unknown key (valid: projection"},
      {"render '" + (dir / "missing_volume.json").string() + "'" + out, 1, "nowhere_4x4x4_uint8.raw: file not found"},
      {"render '" + (dir / "short_volume.json").string() + "'" + out, 1, "truncated data: expected 64 bytes, found 10"},
      {"render '" + scene + "' --set camera.zoom=-1" + out, 1, "camera.zoom: must be positive"},
      {"render '" + scene + "' --set image.width=100000" + out, 1, "image.width: 100000 is out of range 1..16384"},
      {"render '" + scene + "' --out '" + (dir / "no_such_dir" / "x.png").string() + "'", 3, "does not exist"},
      {"render '" + scene + "' --out '" + (dir / "out" / "x.bmp").string() + "'", 3, "unsupported extension '.bmp'"},
      {"render '" + scene + "' --report '" + (dir / "out" / "r.txt").string() + "'", 3, "unsupported extension '.txt'"},
      {"info '" + (dir / "none_2x2x2_uint8.raw").string() + "'", 1, "file not found"},
  };
  for (const auto& c : cases) {
    INFO("parzsweep " << c.args);
    const Run r = run(c.args, dir.path());
    INFO("stderr: " << r.err);
    CHECK(r.code == c.code);
    CHECK_THAT(r.err, Contains(c.message));
    CHECK_THAT(r.err, Contains("parzsweep: error:") || Contains("Error"));
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') <= 2);
    CHECK(fs::is_empty(dir / "out"));  // nothing half-written, no temporary left
  }
}

namespace {

std::vector<json> jsonl(const fs::path& p) {
  std::vector<json> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) out.push_back(json::parse(line));
  return out;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A sweep spec over one generated scene: policies x threads x tilings x repeat.
json sweep_spec(const std::string& scene, json threads, int repeat) {
  return {{"scenes", {scene}},  {"policies", {"fifo", "timestamp-resplit:quantum_ms=5"}},
          {"threads", threads}, {"tiles", {"4x4", "tile:16x16"}},
          {"repeat", repeat},   {"mode", "real"},
          {"images", true}};
}

}  // namespace

TEST_CASE("sweep: a small real sweep writes every documented output", "[cli][sweep]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  test::write_text(dir / "spec.json", sweep_spec("scene.json", {1, 2}, 1).dump());
  const Run dry = run("sweep '" + (dir / "spec.json").string() + "' --dry-run", dir.path());
  INFO(dry.out << dry.err);
  CHECK(dry.code == 0);
  CHECK_THAT(dry.out, Contains("8 runs") && Contains("estimated"));
  CHECK_FALSE(fs::exists(dir / "out"));

  const Run r = run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "out").string() + "'", dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.err, Contains("sweep: 8/8 runs done"));  // plain progress lines off a terminal
  const auto lines = jsonl(dir / "out" / "results.jsonl");
  REQUIRE(lines.size() == 8);
  std::set<std::string> keys;
  for (const auto& l : lines) {
    for (const char* k : {"key", "scene", "set", "policy", "params", "threads", "tiles", "mode", "repeat", "frame_s",
                          "makespan_s", "lower_bound_s", "efficiency", "makespan_over_lb", "counters"})
      CHECK(l.contains(k));
    CHECK(l["identical"] == true);
    keys.insert(l["key"].get<std::string>());
    CHECK(fs::exists(dir / "out" / "runs" / (l["key"].get<std::string>() + ".json")));
    CHECK(fs::exists(dir / "out" / "images" / (l["key"].get<std::string>() + ".exr")));
  }
  CHECK(keys.size() == 8);
  CHECK(lines[4]["policy"] == "timestamp-resplit");  // scenes x policies x threads x tiles x repeat, in order
  CHECK(lines[4]["params"] == "band_rows=4,min_rows=4,quantum_ms=5,ways=0");
  // CSV: the documented header, then one row per run
  std::ifstream csv(dir / "out" / "results.csv");
  std::string header;
  std::getline(csv, header);
  CHECK(header ==
        "key,scene,set,policy,params,threads,tiles,mode,repeat,frame_s,makespan_s,lower_bound_s,work_s,"
        "efficiency,makespan_over_lb,imbalance_max_over_mean,relative_imbalance,splits,steals,shares,points,"
        "faces,fragments,segments,identical,tiling_work_s,common_bound_s,bound_binds,makespan_over_common_bound,"
        "redundant_work_s");
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  CHECK(rows == 8);
  CHECK_THAT(slurp(dir / "out" / "report.html"), Contains("class=\"gantt\""));
  // running it again without --resume would mix two sweeps: refused
  const Run again =
      run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "out").string() + "'", dir.path());
  CHECK(again.code == 3);
  CHECK_THAT(again.err, Contains("give --resume"));
  // an edited spec reruns exactly what changed: threads {1, 2} -> {1, 3}
  test::write_text(dir / "spec.json", sweep_spec("scene.json", {1, 3}, 1).dump());
  const Run edit =
      run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "out").string() + "' --resume", dir.path());
  INFO(edit.out << edit.err);
  REQUIRE(edit.code == 0);
  CHECK_THAT(edit.out, Contains("resume: 4 of 8 runs already recorded") && Contains("4 run now"));
  CHECK(jsonl(dir / "out" / "results.jsonl").size() == 12);
}

TEST_CASE("sweep: killed midway and resumed equals an uninterrupted sweep", "[cli][sweep]") {
  test::ScratchDir dir("cli");
  json scene = small_scene();
  scene["image"] = {{"width", 160}, {"height", 120}};
  test::write_text(dir / "scene.json", scene.dump());
  test::write_text(dir / "spec.json", sweep_spec("scene.json", {1, 2}, 3).dump());  // 24 runs
  const std::string cmd = std::string("'") + PARZ_CLI_PATH + "' sweep '" + (dir / "spec.json").string() + "' --out '";
  // the uninterrupted reference
  REQUIRE(
      run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "full").string() + "'", dir.path()).code ==
      0);
  // SIGKILL once a few runs are recorded, then a torn line as a kill mid-write would leave
  const fs::path part = dir / "part";
  const std::string kill_script = "bash -c \"" + cmd + part.string() + "' >/dev/null 2>&1 & pid=\\$!; " +
                                  "for i in \\$(seq 2000); do n=\\$(cat '" + (part / "results.jsonl").string() +
                                  "' 2>/dev/null | wc -l); [ \\$n -ge 5 ] && break; sleep 0.01; done; kill -9 \\$pid; "
                                  "wait \\$pid 2>/dev/null; true\"";
  REQUIRE(std::system(kill_script.c_str()) == 0);
  const auto before = jsonl(part / "results.jsonl");
  INFO("recorded before the kill: " << before.size());
  REQUIRE(before.size() >= 5);
  REQUIRE(before.size() < 24);
  { std::ofstream(part / "results.jsonl", std::ios::app) << "{\"key\": \"0123"; }  // torn
  const Run resumed =
      run("sweep '" + (dir / "spec.json").string() + "' --out '" + part.string() + "' --resume", dir.path());
  INFO(resumed.out << resumed.err);
  REQUIRE(resumed.code == 0);
  CHECK_THAT(resumed.err, Contains("dropped the torn last line"));
  CHECK_THAT(resumed.out, Contains("resume: " + std::to_string(before.size()) + " of 24 runs already recorded"));
  const auto a = jsonl(dir / "full" / "results.jsonl"), b = jsonl(part / "results.jsonl");
  REQUIRE(b.size() == 24);  // every run recorded exactly once
  std::map<std::string, json> full, resumed_by_key;
  for (const auto& l : a) full[l["key"].get<std::string>()] = l;
  for (const auto& l : b) resumed_by_key[l["key"].get<std::string>()] = l;
  REQUIRE(resumed_by_key.size() == 24);
  for (const auto& [key, l] : full) {
    INFO("run " << key);
    REQUIRE(resumed_by_key.count(key));
    for (const char* k : {"scene", "set", "policy", "params", "threads", "tiles", "mode", "repeat"})
      CHECK(resumed_by_key[key][k] == l[k]);
    // the EXR header carries a capture date, so compare the pixels, bit for bit
    const auto a_img = sweep::read_image(dir / "full" / "images" / (key + ".exr"));
    const auto b_img = sweep::read_image(part / "images" / (key + ".exr"));
    CHECK(sweep::compare(a_img, b_img).bitwise_equal);
  }
}

TEST_CASE("sweep: SIGINT stops after the current run and says how to resume", "[cli][sweep]") {
  test::ScratchDir dir("cli");
  json scene = small_scene();
  scene["image"] = {{"width", 160}, {"height", 120}};
  test::write_text(dir / "scene.json", scene.dump());
  test::write_text(dir / "spec.json", sweep_spec("scene.json", {1, 2}, 3).dump());
  const fs::path out = dir / "out";
  const std::string script = "bash -c \"'" + std::string(PARZ_CLI_PATH) + "' sweep '" + (dir / "spec.json").string() +
                             "' --out '" + out.string() + "' > '" + (dir / "o.txt").string() + "' 2>&1 & pid=\\$!; " +
                             "for i in \\$(seq 2000); do n=\\$(cat '" + (out / "results.jsonl").string() +
                             "' 2>/dev/null | wc -l); [ \\$n -ge 2 ] && break; sleep 0.01; done; kill -INT \\$pid; "
                             "wait \\$pid; echo \\$? > '" +
                             (dir / "code.txt").string() + "'\"";
  std::system(script.c_str());
  const std::string text = slurp(dir / "o.txt");
  INFO(text);
  CHECK(std::stoi(slurp(dir / "code.txt")) == 130);
  CHECK_THAT(text, Contains("interrupted:") && Contains("--resume"));
  const auto lines = jsonl(out / "results.jsonl");
  CHECK(lines.size() >= 2);
  CHECK(lines.size() < 24);
  CHECK(fs::exists(out / "results.csv"));
}

TEST_CASE("sweep: every spec error names its JSON path before anything runs", "[cli][sweep][errors]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  auto spec = [&](auto edit) {
    json s = sweep_spec("scene.json", {1, 2}, 1);
    edit(s);
    return s;
  };
  struct Case {
    json spec;
    std::string message;
  };
  const std::vector<Case> cases = {
      {spec([](json& s) { s["policies"][1] = "timestamp-resplit:quantm_ms=5"; }),
       "policies[1]: policy 'timestamp-resplit': unknown parameter 'quantm_ms' (valid:"},
      {spec([](json& s) { s["policies"][0] = "fifoo"; }), "policies[0]: unknown policy 'fifoo'"},
      {spec([](json& s) {
         s["policies"][0] = json{{"policy", "job-sharing"}, {"grid", {{"band_rows", {1, 0}}}}};
       }),
       "policies[0].grid.band_rows[1]: policy 'job-sharing': band_rows"},
      {spec([](json& s) { s["threds"] = 2; }), "threds: unknown key (valid: scenes"},
      {spec([](json& s) { s["threads"][1] = 0; }), "threads[1]: must be an integer in 1..1024"},
      {spec([](json& s) { s["tiles"][0] = "4by4"; }), "tiles[0]:"},
      {spec([](json& s) { s["scenes"][0] = "none.json"; }), "scenes[0]: scene file"},
      {spec([](json& s) {
         s["scenes"][0] = json{{"file", "scene.json"}, {"sett", 1}};
       }),
       "scenes[0].sett: unknown key"},
      {spec([](json& s) { s["mode"] = "fast"; }), "mode: unknown mode 'fast' (valid: real, simulated, emulated)"},
      {spec([](json& s) {
         s["exclude"] = {{{"polcy", "fifo"}}};
       }),
       "exclude[0].polcy: unknown key"},
      {spec([](json& s) { s["repeat"] = 0; }), "repeat: must be an integer in 1..1000"},
      {spec([](json& s) { s.erase("policies"); }), "policies: missing"},
  };
  for (const auto& c : cases) {
    test::write_text(dir / "spec.json", c.spec.dump());
    const Run r =
        run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "out").string() + "'", dir.path());
    INFO("spec " << c.spec.dump() << "\nstderr: " << r.err);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains(c.message));
    CHECK_FALSE(fs::exists(dir / "out"));
  }
  test::write_text(dir / "spec.json", "{\"scenes\": [");
  CHECK(run("sweep '" + (dir / "spec.json").string() + "' --out x", dir.path()).code == 1);
}

TEST_CASE("sweep: simulated mode and excludes", "[cli][sweep]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  json s = {{"scenes", {json{{"file", "scene.json"}, {"set", {{"camera.azimuth", 37}}}}}},
            {"policies",
             {"static", json{{"policy", "job-sharing"}, {"grid", {{"band_rows", {1, 4}}, {"min_rows", {1, 2}}}}}}},
            {"threads", {1, 4, 256}},
            {"tiles", {"8x8"}},
            {"mode", "simulated"},
            {"exclude", {{{"policy", "static"}, {"threads", 1}}}}};
  test::write_text(dir / "spec.json", s.dump());
  const Run r = run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "out").string() + "'", dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  const auto lines = jsonl(dir / "out" / "results.jsonl");
  CHECK(lines.size() == (1 + 4) * 3 - 1);  // static + a 2x2 grid of job-sharing, 3 P, minus static at 1 thread
  for (const auto& l : lines) {
    CHECK(l["mode"] == "simulated");
    CHECK(l["set"]["camera.azimuth"] == 37);
    CHECK_FALSE((l["policy"] == "static" && l["threads"] == 1));
  }
}

TEST_CASE(
    "sweep: a simulated sweep keeps the profile it measured, takes one in the spec, and says how far it is trusted",
    "[cli][sweep]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  REQUIRE(run("profile '" + (dir / "scene.json").string() + "' --out '" + (dir / "p.json").string() + "'", dir.path())
              .code == 0);
  // a profile as `profile --validate` leaves it: its held-out error, one tiling past the goal
  json prof = json::parse(slurp(dir / "p.json"));
  prof["validation"] = {{{"tiling", "4x4"}, {"median_rel_err", 0.04}, {"p90_rel_err", 0.12}},
                        {{"tiling", "8x8"}, {"median_rel_err", 0.07}, {"p90_rel_err", 0.31}}};
  prof["validation_warning"] = "the cost model misses its goal on 1 of 2 validation tilings: 8x8";
  test::write_text(dir / "validated.json", prof.dump());
  const json spec = {{"scenes", {json{{"file", "scene.json"}, {"profile", "validated.json"}}, "scene.json"}},
                     {"policies", {"fifo"}},
                     {"threads", {1, 8}},
                     {"tiles", {"4x4"}},
                     {"mode", "simulated"}};
  test::write_text(dir / "spec.json", spec.dump());
  const Run r = run("sweep '" + (dir / "spec.json").string() + "' --out '" + (dir / "out").string() + "'", dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  // the measured one is kept; the given one is not measured again
  CHECK(fs::exists(dir / "out" / "profiles" / "scene-1.json"));
  CHECK_FALSE(fs::exists(dir / "out" / "profiles" / "scene-0.json"));
  CHECK(json::parse(slurp(dir / "out" / "profiles" / "scene-1.json"))["format"] == "parzsweep-profile");
  int given = 0, measured = 0;
  for (const auto& l : jsonl(dir / "out" / "results.jsonl")) {
    const json rec = json::parse(slurp(dir / "out" / "runs" / (l["key"].get<std::string>() + ".json")));
    INFO(rec["sweep"].dump());
    CHECK(rec["model"].contains("fit_median_rel_err"));
    CHECK(rec["makespan_over_common_bound"].get<double>() >= 1 - 1e-9);
    CHECK(l.contains("common_bound_s"));
    if (rec["sweep"].contains("profile")) {
      ++given;
      CHECK(rec["model"]["held_out"]["worst_median_rel_err"] == 0.07);
      CHECK(rec["model"]["held_out"]["worst_p90_rel_err"] == 0.31);
      CHECK_THAT(rec["model"]["held_out"]["warning"].get<std::string>(), Contains("8x8"));
    } else {
      ++measured;
      CHECK(rec["model"]["held_out"].is_null());  // not validated: said so, not hidden
    }
    // every measured profile holds its probes' error and the synchronisation it charges
    CHECK(rec["model"]["probes"].size() == 3);
    CHECK(rec["model"]["probe_score"].is_number());
    CHECK(rec["model"]["synchronisation"]["at"].size() == 6);
  }
  CHECK(given == 2);
  CHECK(measured == 2);
  const std::string html = slurp(dir / "out" / "report.html");
  // every profile measured its probes: none is unvalidated; whether the measured ones missed
  // the goal is the host's noise, so only the given ones' verdict is asserted
  CHECK_THAT(html,
             Contains("Model trust:</b> 4 runs are priced by a cost model. 0 of them come from a profile whose error"));
  CHECK_THAT(html, Contains("and 0 simulated ones charge none of the executor's start and wake-up costs"));
  CHECK_THAT(html, Contains("held out 7.0%, 31.0% (worst of 2 tilings), past the goal"));
  CHECK_THAT(html, Contains("validated: not measured"));
  CHECK_THAT(html, Contains("probes whole tiles ") && Contains("synchronisation charged"));
  // `report` reads a sweep's output directory (its runs are in runs/)
  const Run rep = run("report '" + (dir / "out").string() + "' --out '" + (dir / "r.html").string() + "'", dir.path());
  INFO(rep.out << rep.err);
  CHECK(rep.code == 0);
  CHECK_THAT(rep.out, Contains("4 runs"));
  // a profile of another image, or one in a real sweep, is refused before anything runs
  REQUIRE(run("profile '" + (dir / "scene.json").string() + "' --set image.width=40 --out '" +
                  (dir / "other.json").string() + "'",
              dir.path())
              .code == 0);
  json bad = spec;
  bad["scenes"][0]["profile"] = "other.json";
  test::write_text(dir / "bad.json", bad.dump());
  Run e = run("sweep '" + (dir / "bad.json").string() + "' --out '" + (dir / "out2").string() + "'", dir.path());
  INFO("bad spec " << bad.dump() << "\nstderr: " << e.err);
  CHECK(e.code == 1);
  CHECK_THAT(e.err, Contains("scenes[0].profile: the profile is of a 40x48 image, the scene renders 64x48"));
  CHECK_FALSE(fs::exists(dir / "out2"));
  bad = spec;
  bad["mode"] = "real";
  test::write_text(dir / "bad.json", bad.dump());
  e = run("sweep '" + (dir / "bad.json").string() + "' --out '" + (dir / "out2").string() + "'", dir.path());
  CHECK(e.code == 1);
  CHECK_THAT(e.err, Contains("scenes[0].profile: a profile prices simulated and emulated runs"));
}

TEST_CASE("render: a real run carries its tiling's measured common bound beside the error check", "[cli]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  const Run r = run("render '" + (dir / "scene.json").string() +
                        "' --threads 2 --tiles 4x4 --policy job-sharing --report '" + (dir / "r.json").string() + "'",
                    dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Contains("common bound") && Contains("makespan/bound"));
  const json j = json::parse(slurp(dir / "r.json"));
  CHECK(j["bound_source"] == "measured");
  const double work = j["tiling_work_s"].get<double>(), unit = j["indivisible_s"].get<double>();
  CHECK(work > 0);
  CHECK(unit > 0);
  CHECK(unit <= work);
  CHECK(j["common_bound_s"].get<double>() == Approx(std::max(work / 2, unit)));
  CHECK(j["makespan_over_common_bound"].get<double>() ==
        Approx(j["makespan_s"].get<double>() / j["common_bound_s"].get<double>()));
  CHECK(j["redundant_work_s"].get<double>() == Approx(j["work_s"].get<double>() - work));
  // --no-check measures neither the serial image nor the bound's reference frame
  const Run n =
      run("render '" + (dir / "scene.json").string() + "' --no-check --report '" + (dir / "n.json").string() + "'",
          dir.path());
  REQUIRE(n.code == 0);
  CHECK_FALSE(json::parse(slurp(dir / "n.json")).contains("common_bound_s"));
}

TEST_CASE("report: --gantt chooses the runs drawn and traced, --max-gantt how many", "[cli][report]") {
  test::ScratchDir dir("cli");
  test::write_text(dir / "scene.json", small_scene().dump());
  REQUIRE(run("profile '" + (dir / "scene.json").string() + "' --out '" + (dir / "p.json").string() + "'", dir.path())
              .code == 0);
  REQUIRE(run("simulate --profile '" + (dir / "p.json").string() +
                  "' --policies fifo,job-sharing,static --threads 1,4,16 --out '" + (dir / "sim").string() + "'",
              dir.path())
              .code == 0);
  auto charts = [](const std::string& html) {
    std::size_t n = 0;
    for (auto at = html.find("class=\"gantt\""); at != std::string::npos; at = html.find("class=\"gantt\"", at + 1))
      ++n;
    return n;
  };
  const std::string base = "report '" + (dir / "sim").string() + "' --out '" + (dir / "r.html").string() + "'";
  Run r =
      run(base + " --gantt 'policy=job-sharing,P=16' --gantt policy=static --trace '" + (dir / "t.json").string() + "'",
          dir.path());
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK(charts(slurp(dir / "r.html")) == 1 + 3);  // job-sharing at 16, static at every P
  CHECK_THAT(slurp(dir / "r.html"), Contains("4 of 9 runs match the chosen selection"));
  const json trace = json::parse(slurp(dir / "t.json"));
  CHECK(trace["otherData"]["policy"].get<std::string>().rfind("job-sharing", 0) == 0);  // the first match is traced
  CHECK_THAT(r.out, Contains("Chrome trace of job-sharing at P = 16"));
  r = run(base + " --max-gantt 2", dir.path());
  REQUIRE(r.code == 0);
  CHECK(charts(slurp(dir / "r.html")) == 2);
  CHECK_THAT(slurp(dir / "r.html"), Contains("7 more runs in the table only"));
  r = run(base + " --gantt 'polcy=fifo'", dir.path());
  CHECK(r.code == 2);
  CHECK_THAT(r.err, Contains("unknown key 'polcy' (valid: policy, P, mode, scene, tiles)"));
  fs::remove(dir / "r.html");
  r = run(base + " --gantt P=3 --trace '" + (dir / "t2.json").string() + "'", dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("no run matches the --gantt selection"));
  CHECK_FALSE(fs::exists(dir / "r.html"));  // nothing written
}
