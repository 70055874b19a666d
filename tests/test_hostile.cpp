// Hostile but ordinary input: each case a user met, reproduced. Crashes from
// stack exhaustion, runs that left files behind or reported success wrongly, internal errors
// that were the user's input, misleading messages, and the PNG viewers expect. Each case
// asserts the exit code, what the one error line names, and that nothing is left behind.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "parz/scheduling/registry.hpp"
#include "parz/base/error.hpp"
#include "parz/base/json_input.hpp"
#include "parz/base/output.hpp"
#include "parz/sweep/scene.hpp"
#include "parz/sweep/volume_io.hpp"
#include "parz/policies/builtin.hpp"
#include "hostile_support.hpp"
#include "support/support.hpp"

namespace fs = std::filesystem;
using namespace parz;
using Catch::Matchers::Contains;
using nlohmann::json;
using namespace parz::test::hostile;

namespace {

std::string nested(int depth) { return std::string(depth, '[') + "1" + std::string(depth, ']'); }

}  // namespace

TEST_CASE("unbounded text does not exhaust the stack: long NRRD numbers, long paths, deep JSON", "[hostile]") {
  test::ScratchDir dir("hostile");
  // a 50,000-character number in space directions (std::regex's recursive matcher crashed)
  const std::string big(50000, '1');
  test::write_text(dir / "long.nhdr",
                   "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspace dimension: 3\n"
                   "space directions: (" +
                       big + ",0,0) (0,1,0) (0,0,1)\nencoding: raw\n\n" + std::string(8, '\0'));
  CHECK_THROWS_WITH(sweep::read_volume(dir / "long.nhdr"), Contains("space directions"));
  auto r = cli("info " + q(dir / "long.nhdr"), dir.path());
  CHECK(r.code == 1);
  check_one_line(r);

  // a 60,000-character volume path (the raw-name pattern match crashed)
  const std::string long_name = std::string(60000, 'a') + "_2x2x2_uint8.raw";
  CHECK_THROWS_AS(sweep::read_volume(dir / long_name), parz::InputError);
  r = cli("info " + q(dir / long_name), dir.path());
  CHECK(r.code == 1);
  check_one_line(r);
  CHECK_THAT(r.err, Contains("bytes cut"));
  json s = small_scene();
  s["volume"] = {{"path", long_name}};
  test::write_text(dir / "longpath.json", s.dump());
  r = cli("render " + q(dir / "longpath.json") + " --no-check", dir.path());
  CHECK(r.code == 1);
  check_one_line(r);

  // JSON nested 100,000 deep as a scene value and as a --set value
  test::write_text(dir / "deep.json",
                   R"({"volume": {"generator": "blobs"}, "transfer_function": {"preset": "threshold", "threshold": )" +
                       nested(100000) + "}}");
  r = cli("render " + q(dir / "deep.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("nested deeper than 64"));
  CHECK_THAT(r.err, Contains("transfer_function.threshold"));
  test::write_text(dir / "scene.json", small_scene().dump());
  r = cli("render " + q(dir / "scene.json") + " --set 'camera.azimuth=" + nested(60000) + "'", dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("nested deeper than 64"));
  CHECK_THAT(r.err, Contains("--set camera.azimuth"));
  CHECK_THROWS_WITH(parz::parse_json(nested(parz::kMaxJsonDepth + 1), "x"), Contains("nested deeper"));
  CHECK(parz::parse_json(nested(parz::kMaxJsonDepth), "x").is_array());
}

TEST_CASE("duplicate JSON keys are refused with their path; numbers must fit a double", "[hostile]") {
  CHECK_THROWS_WITH(parz::parse_json(R"({"camera": {"azimuth": 1, "azimuth": 2}})", "s.json"),
                    Contains("s.json: camera.azimuth: key given twice"));
  CHECK_THROWS_WITH(parz::parse_json(R"({"a": [{"b": 1}, {"b": 1, "b": 2}]})", "s.json"),
                    Contains("a[1].b: key given twice"));
  CHECK(parz::parse_json(R"({"a": {"b": 1}, "c": {"b": 1}})", "s.json")["c"]["b"] == 1);  // same key, other objects
  CHECK_THROWS_WITH(parz::parse_json(R"({"image": {"width": 1e999}})", "s.json"), Contains("number overflow"));

  test::ScratchDir dir("hostile");
  test::write_text(dir / "huge.json", R"({"volume": {"generator": "blobs"}, "image": {"width": 1e999}})");
  auto r = cli("render " + q(dir / "huge.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("huge.json"));
  CHECK_THAT(r.err, Contains("number overflow"));
  test::write_text(dir / "scene.json", small_scene().dump());
  r = cli("render " + q(dir / "scene.json") + " --set image.width=1e999", dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("image.width"));
  test::write_text(dir / "dup.json", R"({"volume": {"generator": "blobs"}, "camera": {"zoom": 1, "zoom": 2}})");
  r = cli("render " + q(dir / "dup.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("camera.zoom: key given twice"));
}

TEST_CASE("null, a directory as the scene and a number where an array belongs name the key", "[hostile]") {
  test::ScratchDir dir("hostile");
  test::write_text(dir / "scene.json", small_scene().dump());
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"transfer_function.max_opacity=null", "transfer_function.max_opacity"},
      {"transfer_function.unit_distance=null", "transfer_function.unit_distance"},
      {"volume.fM=null", "volume.fM"},
      {"volume.alpha=null", "volume.alpha"}};
  for (const auto& [set, key] : cases) {
    const auto r = cli("render " + q(dir / "scene.json") + " --set " + set, dir.path());
    INFO(set << ": " << r.err);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains(key + ": expected a number, got null"));
  }
  for (const auto& [gen, key] : std::vector<std::pair<std::string, std::string>>{
           {"constant", "value"}, {"shell", "radius"}, {"shell", "thickness"}}) {
    json s = small_scene();
    s["volume"] = {{"generator", gen}, {key, nullptr}};
    test::write_text(dir / "null.json", s.dump());
    const auto r = cli("render " + q(dir / "null.json"), dir.path());
    INFO(gen << "." << key << ": " << r.err);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("volume." + key + ": expected a number, got null"));
  }
  for (const char* key : {"sigma", "amplitude"}) {
    json s = small_scene();
    s["volume"] = {{"generator", "blobs"}, {"blobs", {{{"centre", {0.5, 0.5, 0.5}}, {key, nullptr}}}}};
    test::write_text(dir / "null.json", s.dump());
    const auto r = cli("render " + q(dir / "null.json"), dir.path());
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains(std::string("volume.blobs[0].") + key + ": expected a number, got null"));
  }
  // null threshold keeps its documented meaning (the data's minimum)
  CHECK(
      cli("render " + q(dir / "scene.json") + " --no-check --set transfer_function.threshold=null", dir.path()).code ==
      0);

  fs::create_directory(dir / "adir");
  auto r = cli("render " + q(dir / "adir"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("is a directory"));

  r = cli("demo --out " + q(dir / "demo") + " --set volume.size=5", dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("volume.size"));
  CHECK_FALSE(fs::exists(dir / "demo"));  // a failed demo removes the directory it created
}

TEST_CASE("sizes the memory cannot hold are refused before allocating, naming the key", "[hostile]") {
  if (PARZ_SANITIZED) {  // ASan reserves terabytes of shadow address space: no program starts under ulimit -v
    test::skip("ulimit -v cases need an uninstrumented build (the default build runs them)");
    return;
  }
  test::ScratchDir dir("hostile");
  json s = small_scene();
  s["image"] = {{"width", 16384}, {"height", 16384}};
  test::write_text(dir / "big_image.json", s.dump());
  const std::string limit = "ulimit -v 4000000;";
  auto r = cli("render " + q(dir / "big_image.json") + " --out " + q(dir / "x.png"), dir.path(), limit);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("image.width x image.height = 16384x16384"));
  CHECK_THAT(r.err, Contains("needs"));
  s = small_scene();
  s["volume"]["size"] = {2048, 2048, 512};
  test::write_text(dir / "big_volume.json", s.dump());
  r = cli("render " + q(dir / "big_volume.json"), dir.path(), limit);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("volume.size"));
  CHECK_THAT(r.err, Contains("needs"));
  // a gzip NRRD declaring 1024^3 samples over a 1 MB stream
  test::write_bytes(dir / "zeros.gz", test::gzip(std::vector<unsigned char>(1 << 20, 0)));
  test::write_text(dir / "big.nhdr",
                   "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1024 1024 1024\nencoding: gzip\ndata file: zeros.gz\n");
  r = cli("info " + q(dir / "big.nhdr"), dir.path(), limit);
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("sizes"));
  CHECK_THAT(r.err, Contains("needs"));
  CHECK(leftovers(dir.path(), {"big_image.json", "big_volume.json", "zeros.gz", "big.nhdr"}).empty());
}

TEST_CASE("a gzip stream shorter than its header declares is read as it arrives, not allocated up front", "[hostile]") {
  test::ScratchDir dir("hostile");
  // 512x512x1024 bytes declared (256 MiB), 1 MiB of data: the old reader zero-filled 256 MiB first
  test::write_bytes(dir / "short.gz", test::gzip(std::vector<unsigned char>(1 << 20, 7)));
  test::write_text(dir / "short.nhdr",
                   "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 512 512 1024\nencoding: gzip\ndata file: short.gz\n");
  int fds[2];
  REQUIRE(::pipe(fds) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {  // the child measures its own peak resident memory around the read
    rusage before{}, after{};
    ::getrusage(RUSAGE_SELF, &before);
    std::string msg;
    try {
      sweep::read_volume(dir / "short.nhdr");
      msg = "no error";
    } catch (const parz::InputError& e) {
      msg = e.what();
    }
    ::getrusage(RUSAGE_SELF, &after);
    msg = std::to_string(after.ru_maxrss - before.ru_maxrss) + "\n" + msg;
    [[maybe_unused]] auto n = ::write(fds[1], msg.data(), msg.size());
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string got;
  char buf[4096];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) got.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  ::waitpid(pid, nullptr, 0);
  INFO(got);
  const long grew_kb = std::stol(got.substr(0, got.find('\n')));
  CHECK(grew_kb < 200 * 1024);  // the old reader: 256 MiB; now the 64 MiB reservation is never touched past the data
  CHECK_THAT(got, Contains("truncated data"));
  CHECK_THAT(got, Contains("found 1048576"));
}

TEST_CASE("a tile grid with more tiles than pixels is refused at once", "[hostile]") {
  test::ScratchDir dir("hostile");
  json s = small_scene();
  s["image"] = {{"width", 64}, {"height", 64}};
  test::write_text(dir / "scene.json", s.dump());
  const auto t0 = std::chrono::steady_clock::now();
  auto r = cli("render " + q(dir / "scene.json") + " --tiles 2000000000x1", dir.path());
  const double s_taken = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(r.code == 2);
  CHECK_THAT(r.err, Contains("more tile columns than pixels across"));
  INFO("took " << s_taken << " s");  // informational: was 17 s and 2.2 GB
  r = cli("simulate " + q(dir / "scene.json") + " --tiles 1x65 --threads 2 --out " + q(dir / "sim"), dir.path());
  CHECK(r.code == 2);
  CHECK_THAT(r.err, Contains("more tile rows than pixels down"));
  // the library still accepts such a grid (empty tiles dropped), in time bounded by the image
  CHECK(sched::make_tiles(64, 64, sched::TileSpec::by_count(2000000000, 1)).size() == 64);
}

TEST_CASE("a failed write reports failure and leaves nothing; outputs land together or not at all", "[hostile]") {
  test::ScratchDir dir("hostile");
  json s = small_scene();
  s["image"] = {{"width", 256}, {"height", 256}};
  test::write_text(dir / "scene.json", s.dump());
  // a file-size limit of 4 KiB: the PNG (tens of KB) cannot be written
  auto r =
      cli("render " + q(dir / "scene.json") + " --no-check --out " + q(dir / "img.png"), dir.path(), "ulimit -f 4;");
  INFO(r.out << r.err);
  CHECK(r.code == 3);
  CHECK_THAT(r.err, Contains("img.png: write failed: File too large"));
  CHECK_FALSE(r.out.find("wrote") != std::string::npos);
  CHECK(leftovers(dir.path(), {"scene.json"}).empty());

  // the image fits, the report (256 tasks) does not: neither may remain
  s["image"] = {{"width", 16}, {"height", 16}};
  test::write_text(dir / "scene.json", s.dump());
  r = cli("render " + q(dir / "scene.json") + " --no-check --tiles 16x16 --out " + q(dir / "img.png") + " --report " +
              q(dir / "r.json"),
          dir.path(), "ulimit -f 8;");
  INFO(r.out << r.err);
  CHECK(r.code == 3);
  CHECK_THAT(r.err, Contains("r.json: write failed: File too large"));
  CHECK(leftovers(dir.path(), {"scene.json"}).empty());

  // a full disk, where this machine lets the test mount a tiny tmpfs (root)
  fs::create_directory(dir / "full");
  if (::geteuid() == 0 &&
      std::system(("mount -t tmpfs -o size=16k tmpfs " + q(dir / "full") + " 2>/dev/null").c_str()) == 0) {
    s["image"] = {{"width", 512}, {"height", 512}};
    test::write_text(dir / "scene.json", s.dump());
    r = cli("render " + q(dir / "scene.json") + " --no-check --out " + q(dir / "full" / "img.exr"), dir.path());
    const auto left = leftovers(dir / "full", {});
    std::system(("umount " + q(dir / "full")).c_str());
    INFO(r.err);
    CHECK(r.code == 3);
    CHECK_THAT(r.err, Contains("No space left on device"));
    CHECK(left.empty());
  } else {
    WARN("full-disk case not run: mounting a tmpfs needs root (the file-size limit cases above ran)");
  }
}

TEST_CASE("a scene path with bytes that are not UTF-8 still gets its report", "[hostile]") {
  test::ScratchDir dir("hostile");
  const std::string name = "sc\xe9ne.json";  // Latin-1 e-acute
  test::write_text(dir / name, small_scene().dump());
  const auto r =
      cli("render " + q(dir / name) + " --no-check --out " + q(dir / "img.png") + " --report " + q(dir / "r.json"),
          dir.path());
  INFO(r.err);
  REQUIRE(r.code == 0);
  const json j = json::parse(test::read_text(dir / "r.json"));
  CHECK_THAT(j["scene"].get<std::string>(), Contains("sc\xef\xbf\xbdne.json"));  // U+FFFD replaces the byte
  CHECK(leftovers(dir.path(), {name, "img.png", "r.json"}).empty());
}

TEST_CASE("SIGINT and SIGTERM remove the temporaries of outputs being written", "[hostile]") {
  test::ScratchDir dir("hostile");
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      parz::install_cleanup_handlers();
      parz::StagedFile a(dir / "a.png"), b(dir / "b.json");
      a.write("half an image");
      b.write("{\"half\":");
      ::raise(sig);
      ::_exit(0);  // not reached: the handler re-raises with the default action
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    CHECK(WIFSIGNALED(status));
    CHECK(WTERMSIG(status) == sig);
    CHECK(leftovers(dir.path(), {}).empty());
  }
  // and through the program: a large render interrupted at several moments leaves either
  // nothing or whole files, never a temporary
  json s = small_scene();
  s["image"] = {{"width", 1024}, {"height", 1024}};
  test::write_text(dir / "scene.json", s.dump());
  for (int delay_ms : {50, 150, 300, 600}) {
    const std::string cmd = "{ '" + std::string(PARZ_CLI_PATH) + "' render " + q(dir / "scene.json") +
                            " --no-check --out " + q(dir / "img.exr") + " --report " + q(dir / "r.json") +
                            " >/dev/null 2>&1 & pid=$!; sleep " + std::to_string(delay_ms / 1000.0) +
                            "; kill -TERM $pid; wait $pid; } 2>/dev/null";
    std::system(cmd.c_str());
    for (const auto& n : leftovers(dir.path(), {"scene.json", "img.exr", "r.json"})) FAIL("left behind: " << n);
    CHECK(fs::exists(dir / "img.exr") == fs::exists(dir / "r.json"));
    fs::remove(dir / "img.exr");
    fs::remove(dir / "r.json");
  }
}

TEST_CASE("volume file errors say what is wrong", "[hostile]") {
  test::ScratchDir dir("hostile");
  std::vector<unsigned char> data(64, 3);
  auto gz = test::gzip(data);
  auto nhdr = [&](const std::string& name, const std::vector<unsigned char>& payload) {
    test::write_bytes(dir / (name + ".gz"), payload);
    test::write_text(dir / (name + ".nhdr"),
                     "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\ndata file: " + name + ".gz\n");
    return dir / (name + ".nhdr");
  };
  auto cut = gz;
  cut.resize(cut.size() - 8);  // the CRC and length trailer missing
  CHECK_THROWS_WITH(sweep::read_volume(nhdr("notrailer", cut)), Contains("without its trailer"));
  auto junk = gz;
  for (unsigned char c : std::string("JUNKJUNK")) junk.push_back(c);
  CHECK_THROWS_WITH(sweep::read_volume(nhdr("junk", junk)), Contains("8 bytes of trailing junk"));
  auto two = gz;  // two gzip members, as `cat a.gz b.gz` makes, are valid
  const auto half = test::gzip(std::vector<unsigned char>(32, 3));
  two = half;
  two.insert(two.end(), half.begin(), half.end());
  CHECK(sweep::read_volume(nhdr("two", two)).count() == 64);

  test::write_text(dir / "list.nhdr",
                   "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 2\nencoding: raw\n"
                   "data file: LIST\nslice0.raw\nslice1.raw\n");
  CHECK_THROWS_WITH(sweep::read_volume(dir / "list.nhdr"),
                    Contains("'data file: LIST' (one slice file per line) is not supported"));

  // a raw file whose name carries no layout: the message says what the user can do, and the
  // scene can give the layout
  test::write_bytes(dir / "plain.raw", std::vector<unsigned char>(16 + 4 * 4 * 4, 9));
  CHECK_THROWS_WITH(sweep::read_volume(dir / "plain.raw"), Contains("volume.dims and volume.type"));
  json s = small_scene();
  s["volume"] = {{"path", "plain.raw"}, {"dims", {4, 4, 4}}, {"type", "uint8"}, {"byte_offset", 16}};
  test::write_text(dir / "plain.json", s.dump());
  auto r = cli("render " + q(dir / "plain.json") + " --no-check", dir.path());
  INFO(r.err);
  CHECK(r.code == 0);
  s["volume"]["byte_offset"] = 15;
  test::write_text(dir / "plain.json", s.dump());
  r = cli("render " + q(dir / "plain.json") + " --no-check", dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("trailing bytes"));

  // spacing out of range names the field, in a header and in a scene
  test::write_text(dir / "sp.nhdr",
                   "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nspacings: 1e300 1 1\n"
                   "encoding: gzip\ndata file: junk.gz\n");
  CHECK_THROWS_WITH(sweep::read_volume(dir / "sp.nhdr"), Contains("spacings: '1e300' must lie in"));
  s = small_scene();
  s["volume"]["spacing"] = {1e300, 1, 1};
  test::write_text(dir / "sp.json", s.dump());
  r = cli("render " + q(dir / "sp.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("volume.spacing[0]: must lie in"));
}

TEST_CASE("errors from the camera, transfer function and kernel name the scene file and the key", "[hostile]") {
  test::ScratchDir dir("hostile");
  json s = small_scene();
  s["camera"]["elevation"] = 90;
  test::write_text(dir / "up.json", s.dump());
  auto r = cli("render " + q(dir / "up.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("up.json: camera.elevation"));
  for (double d : {1e300, 1e-300}) {
    s = small_scene();
    s["camera"] = {{"projection", "perspective"}, {"distance", d}};
    test::write_text(dir / "far.json", s.dump());
    r = cli("render " + q(dir / "far.json"), dir.path());
    INFO(d << ": " << r.err);
    CHECK(r.code == 1);
    CHECK_THAT(r.err, Contains("far.json: camera.distance"));
  }
  s = small_scene();
  s["transfer_function"] = {{"color", {{0, -1, 0, 0}, {1, 1, 1, 1}}}, {"opacity", {{0, 0}, {1, 1}}}};
  test::write_text(dir / "tf.json", s.dump());
  r = cli("render " + q(dir / "tf.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("tf.json: transfer_function.color[0]: colours must be >= 0"));
  // more samples along an axis than the kernel's vertex keys hold
  test::write_bytes(dir / "wide_1048576x2x1_uint8.raw", std::vector<unsigned char>(1048576 * 2, 1));
  s = small_scene();
  s["volume"] = {{"path", "wide_1048576x2x1_uint8.raw"}};
  test::write_text(dir / "wide.json", s.dump());
  r = cli("render " + q(dir / "wide.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("wide.json"));
  CHECK_THAT(r.err, Contains("at most 1048575 per axis"));
  // a NUL in volume.path, and a 10 MB value: one clean, short line
  s = small_scene();
  s["volume"] = {{"path", std::string("a\0b.raw", 7)}};
  test::write_text(dir / "nul.json", s.dump());
  r = cli("render " + q(dir / "nul.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("volume.path: contains a NUL byte"));
  s = small_scene();
  s["camera"]["projection"] = std::string(10'000'000, 'p');
  test::write_text(dir / "longvalue.json", s.dump());
  r = cli("render " + q(dir / "longvalue.json"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("camera.projection"));
  check_one_line(r);
}

TEST_CASE("policy specs have one strict grammar everywhere", "[hostile]") {
  const auto& reg = policies::builtin_registry();
  for (const char* bad : {"fifo:", "work-stealing:grain=1,", "work-stealing:grain=1,,", "work-stealing:grain=0x10",
                          "work-stealing:grain= 4", "work-stealing:grain=inf", "work-stealing:,grain=1"}) {
    INFO(bad);
    CHECK_THROWS_AS(reg.create(bad), sched::PolicyError);
  }
  CHECK(reg.create("work-stealing:grain=16")->params() == "grain=16");
  CHECK(reg.create("timestamp-resplit:quantum_ms=1.5e-1")->name() == "timestamp-resplit");

  test::ScratchDir dir("hostile");
  test::write_text(dir / "scene.json", small_scene().dump());
  for (const std::string bad : {"fifo:", "work-stealing:grain=1,", "work-stealing:grain=0x10"}) {
    auto r = cli("render " + q(dir / "scene.json") + " --policy '" + bad + "'", dir.path());
    INFO(bad << ": " << r.err);
    CHECK(r.code == 2);
    r = cli("simulate " + q(dir / "scene.json") + " --policies '" + bad + "' --out " + q(dir / "s"), dir.path());
    CHECK(r.code == 2);
  }
  CHECK(leftovers(dir.path(), {"scene.json"}).empty());
}

TEST_CASE("info, convert and scenes take MetaImage, VTI and NIfTI", "[hostile][formats]") {
  test::ScratchDir dir("hostile");
  const fs::path formats = fs::path(PARZ_SOURCE_DIR) / "tests" / "data" / "formats";
  for (const char* f : {"mha_int16_z.mha", "vti_appended_raw_z.vti", "nifti1_uint16.nii.gz"}) {
    auto r = cli("info " + q(formats / f), dir.path());
    INFO(f << ": " << r.err);
    CHECK(r.code == 0);
    CHECK_THAT(r.out, Contains("5 x 4 x 3"));
    r = cli("convert " + q(formats / f) + " " + q(dir / "out.nhdr"), dir.path());
    CHECK(r.code == 0);
    CHECK(sweep::read_volume(dir / "out.nhdr").samples == sweep::read_volume(formats / f).samples);
    json s = small_scene();
    s["volume"] = {{"path", (formats / f).string()}};
    test::write_text(dir / "scene.json", s.dump());
    r = cli("render " + q(dir / "scene.json") + " --threads 2 --tiles 4x4", dir.path());
    CHECK(r.code == 0);
    CHECK_THAT(r.out, Contains("bit-identical"));
  }
  auto r = cli("convert " + q(formats / "mha_uint8.mha") + " " + q(dir / "out.vtk"), dir.path());
  CHECK(r.code == 3);
  CHECK_THAT(r.err, Contains("valid: .nhdr"));
  r = cli("convert " + q(dir / "none.mha") + " " + q(dir / "o.nhdr"), dir.path());
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Contains("file not found"));
}
