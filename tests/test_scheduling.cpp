// The scheduling framework's contract, tested over the whole registry: every policy (new ones
// are picked up automatically) x thread counts x tile grids x image sizes x cost shapes.
// A failure prints how to reproduce it: policy, threads, tiles, image, shape and seed.
#include <catch2/catch.hpp>

#include <chrono>
#include <cstdlib>
#include <thread>

#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"
#include "parz/scheduling/registry.hpp"
#include "support/synthetic.hpp"
#include "support/trace_check.hpp"

using namespace parz;
using Catch::Matchers::Contains;
using parz::test::CostShape;
using parz::test::SyntheticRenderer;

namespace {

/// Every registered policy with its defaults, plus its stress settings (PolicyTraits::stress),
/// which make the splitting policies split even on tiny frames, so that their split paths are
/// exercised too.
std::vector<std::string> policy_specs() { return policies::builtin_registry().contract_specs(); }

struct Grid {
  std::string name;
  sched::TileSpec spec;
};

std::string run_case(sched::Executor& ex, const std::string& spec, const Grid& grid, int w, int h, CostShape shape,
                     std::uint64_t seed) {
  const auto tiles = sched::make_tiles(w, h, grid.spec);
  const sched::Rect hot = tiles.empty() ? sched::Rect{} : tiles[tiles.size() / 3];
  SyntheticRenderer r(w, h, shape, seed, hot);
  auto policy = policies::builtin_registry().create(spec);
  test::CountingObserver obs;
  const sched::Trace trace = ex.run(*policy, r, tiles, &obs);
  if (auto e = r.check_exactly_once(); !e.empty()) return "renderer visits: " + e;
  if (auto e = test::check_trace(trace, w, h); !e.empty()) return "trace: " + e;
  if (auto e = obs.check(); !e.empty()) return "observer: " + e;
  if (trace.failed) return "frame failed: " + trace.failure;
  return {};
}

void contract_matrix(const std::vector<std::pair<int, int>>& sizes, const std::vector<Grid>& grids) {
  const std::vector<int> threads = {1, 2, 3, 4, 8, 16};
  const std::vector<CostShape> shapes = {CostShape::uniform, CostShape::skewed, CostShape::random};
  int frames = 0;
  for (int n : threads) {
    sched::Executor ex(n);
    for (const auto& spec : policy_specs())
      for (const auto& grid : grids)
        for (const auto& [w, h] : sizes)
          for (CostShape shape : shapes) {
            const std::uint64_t seed = 1234 + static_cast<std::uint64_t>(frames);
            const std::string problem = run_case(ex, spec, grid, w, h, shape, seed);
            INFO("reproduce: policy " << spec << ", threads " << n << ", tiles " << grid.name << ", image " << w << "x"
                                      << h << ", shape " << test::to_string(shape) << ", seed " << seed);
            REQUIRE(problem == "");
            ++frames;
          }
  }
  std::printf("contract: %d frames checked\n", frames);
}

}  // namespace

TEST_CASE("tile grids by count and by pixel size", "[unit][scheduling]") {
  using sched::Rect;
  using sched::TileSpec;
  auto t = sched::make_tiles(10, 7, TileSpec::by_count(3, 2));
  REQUIRE(t.size() == 6);
  CHECK(t[0] == Rect{0, 0, 3, 3});
  CHECK(t[2] == Rect{6, 0, 10, 3});
  CHECK(t[5] == Rect{6, 3, 10, 7});
  auto s = sched::make_tiles(10, 7, TileSpec::by_size(4, 4));  // ragged last column and row
  REQUIRE(s.size() == 6);
  CHECK(s[2] == Rect{8, 0, 10, 4});
  CHECK(s[5] == Rect{8, 4, 10, 7});
  CHECK(sched::make_tiles(0, 0, TileSpec::by_count(2, 2)).empty());
  CHECK(sched::make_tiles(5, 3, TileSpec::by_count(2, 10)).size() == 6);  // more tiles than rows: empty ones dropped
  CHECK(sched::make_tiles(3, 2, TileSpec::by_size(1, 1)).size() == 6);
  CHECK(TileSpec::parse("7x13", TileSpec::Kind::count).a == 7);
  CHECK(TileSpec::parse("64x32", TileSpec::Kind::size).b == 32);
  CHECK_THROWS_WITH(TileSpec::parse("7by13", TileSpec::Kind::count), Contains("'7by13' is not of the form AxB"));
  CHECK_THROWS_WITH(TileSpec::parse("0x4", TileSpec::Kind::count), Contains("must be >= 1"));
  CHECK_THROWS_AS(TileSpec::parse("4x", TileSpec::Kind::size), std::invalid_argument);
  // one text form everywhere: what str() writes, from_text reads back
  for (const auto& s : {TileSpec::by_count(4, 3), TileSpec::by_size(64, 48), TileSpec::by_size(1, 1)}) {
    const auto t = TileSpec::from_text(s.str());
    CHECK(t.kind == s.kind);
    CHECK(t.a == s.a);
    CHECK(t.b == s.b);
  }
  CHECK(TileSpec::from_text("tile:32x16").kind == TileSpec::Kind::size);  // sweep specs' older form
  CHECK_THROWS_WITH(TileSpec::from_text("64x64pix"), Contains("a tiling is CxR") && Contains("WxHpx"));
  CHECK_THROWS_WITH(TileSpec::from_text("0x0px"), Contains(">= 1"));
}

TEST_CASE("registry: names, parameters, defaults and loud rejection", "[unit][scheduling][errors]") {
  const auto& reg = policies::builtin_registry();
  const std::vector<std::string> expected = {
      "static", "fifo", "priority-points", "work-stealing", "job-sharing", "timestamp-resplit", "previous-frame"};
  CHECK(reg.names() == expected);
  CHECK_NOTHROW(reg.find(reg.default_policy));
  for (const auto& info : reg.all()) {
    INFO(info.name);
    CHECK_FALSE(info.description.empty());
    CHECK_FALSE(info.granularity.empty());
    CHECK_FALSE(info.determinism.empty());
    CHECK_FALSE(info.locking.empty());
    CHECK_FALSE(info.origin.empty());
    CHECK(reg.create(info.name)->name() == info.name);
    CHECK_THAT(reg.help(), Contains(info.name) && Contains(info.description));
  }
  CHECK_THROWS_WITH(reg.create("fifoo"), Contains("unknown policy 'fifoo'") && Contains("valid: static, fifo"));
  CHECK_THROWS_WITH(reg.create("timestamp-resplit:quantum=5"),
                    Contains("unknown parameter 'quantum'") && Contains("quantum_ms") && Contains("min_rows"));
  CHECK_THROWS_WITH(reg.create("timestamp-resplit:min_rows=0"), Contains("min_rows=0 is out of range 1.."));
  CHECK_THROWS_WITH(reg.create("timestamp-resplit:min_rows=2.5"), Contains("must be an integer"));
  CHECK_THROWS_WITH(reg.create("timestamp-resplit:quantum_ms=abc"), Contains("'abc' is not a decimal number"));
  CHECK_THROWS_WITH(reg.create("timestamp-resplit:min_rows=2,min_rows=3"), Contains("given twice"));
  CHECK_THROWS_WITH(reg.create("fifo:x=1"), Contains("unknown parameter 'x'") && Contains("takes no parameters"));
  CHECK_THROWS_WITH(reg.create("job-sharing:band_rows"), Contains("is not key=value"));
  const auto p = reg.create("timestamp-resplit:quantum_ms=5,min_rows=4");
  CHECK_THAT(p->params(), Contains("quantum_ms=5") && Contains("min_rows=4"));
  sched::Registry r2;
  policies::register_builtin(r2);
  CHECK_THROWS_WITH(policies::register_builtin(r2), Contains("registered twice"));
}

TEST_CASE("executor rejects bad thread counts", "[unit][scheduling][errors]") {
  CHECK_THROWS_WITH(sched::Executor(0), Contains("threads must be in 1..1024, got 0"));
  CHECK_THROWS_AS(sched::Executor(-3), std::invalid_argument);
  CHECK_THROWS_AS(sched::Executor(5000), std::invalid_argument);
}

TEST_CASE("every policy renders every pixel exactly once: small images", "[invariant][scheduling]") {
  contract_matrix({{0, 0}, {1, 1}, {5, 3}}, {{"1x1", sched::TileSpec::by_count(1, 1)},
                                             {"2x2", sched::TileSpec::by_count(2, 2)},
                                             {"7x13", sched::TileSpec::by_count(7, 13)},
                                             {"9x40 (more tiles than rows)", sched::TileSpec::by_count(9, 40)},
                                             {"1x1px", sched::TileSpec::by_size(1, 1)}});
}

TEST_CASE("every policy renders every pixel exactly once: odd 301x157 image", "[invariant][scheduling]") {
  contract_matrix({{301, 157}}, {{"1x1", sched::TileSpec::by_count(1, 1)},
                                 {"2x2", sched::TileSpec::by_count(2, 2)},
                                 {"7x13", sched::TileSpec::by_count(7, 13)},
                                 {"5x200 (more tiles than rows)", sched::TileSpec::by_count(5, 200)}});
}

TEST_CASE("every policy renders every pixel exactly once: one-pixel tiles on 301x157",
          "[invariant][scheduling][large]") {
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
  // Under the sanitizers (the thread sanitizer about 20 times slower, address 5-10) a quarter of
  // the pixels: 11,929 one-pixel tasks a frame still keep every worker in the policies'
  // hand-outs; the full size runs in the default build.
  contract_matrix({{151, 79}}, {{"1x1px", sched::TileSpec::by_size(1, 1)}});
#else
  contract_matrix({{301, 157}}, {{"1x1px", sched::TileSpec::by_size(1, 1)}});
#endif
}

TEST_CASE("the trace records decisions: splits, steals and shares happen and cover nothing twice",
          "[unit][scheduling]") {
  // Timing decides how many, so only their consistency is asserted, and that a forced split happens.
  sched::Executor ex(2);
  SyntheticRenderer r(64, 64, CostShape::uniform, 7);
  // 1 ms bands: the 64-row task lasts 64 ms, so the idle worker gets a core in time to see a
  // passed stamp even on a loaded machine (200 us bands missed it once at load average 4)
  r.set_band_delay_us(1000);
  const auto tiles = sched::make_tiles(64, 64, sched::TileSpec::by_count(1, 1));
  auto ts = policies::builtin_registry().create("timestamp-resplit:quantum_ms=0.05,min_rows=1,band_rows=1");
  const auto trace = ex.run(*ts, r, tiles);
  CHECK(test::check_trace(trace, 64, 64) == "");
  std::size_t splits = 0;
  for (const auto& e : trace.events) splits += e.kind == sched::EventKind::split;
  CHECK(splits >= 2);  // a 64-row task with 1 ms bands passes a 50 us stamp after its first band
  CHECK(trace.tasks.size() >= 3);
  CHECK(trace.work_end_s >= trace.work_begin_s);
  CHECK(trace.frame_s >= trace.work_end_s);
}

TEST_CASE("1000 frames per policy with random per-band delays: no loss, no duplicate", "[stress][scheduling]") {
  const int frames = std::getenv("PARZ_STRESS_FRAMES") ? std::atoi(std::getenv("PARZ_STRESS_FRAMES")) : 1000;
  const auto tiles = sched::make_tiles(48, 32, sched::TileSpec::by_count(4, 4));
  sched::Executor ex(3);  // more workers than cores: preemption in the middle of decisions
  for (const auto& spec : policy_specs()) {
    auto policy = policies::builtin_registry().create(spec);
    SyntheticRenderer r(48, 32, CostShape::random, 99);
    for (int f = 0; f < frames; ++f) {
      r.reset_visits();
      r.set_band_delay_us(f % 7 == 0 ? 40 : 3);
      test::CountingObserver obs;
      const auto trace = ex.run(*policy, r, tiles, &obs);
      std::string problem = r.check_exactly_once();
      if (problem.empty()) problem = test::check_trace(trace, 48, 32);
      if (problem.empty()) problem = obs.check();
      INFO("reproduce: policy " << spec << ", threads 3, tiles 4x4, image 48x32, frame " << f);
      REQUIRE(problem == "");
    }
  }
  std::printf("stress: %d frames per policy x %zu policy settings\n", frames, policy_specs().size());
}

TEST_CASE("a renderer that throws stops the frame cleanly under every policy", "[unit][scheduling][faults]") {
  const auto tiles = sched::make_tiles(40, 30, sched::TileSpec::by_count(5, 6));
  for (int n : {1, 2, 4}) {
    sched::Executor ex(n);
    for (const auto& spec : policy_specs()) {
      for (std::uint64_t k : {1ull, 4ull, 17ull}) {
        INFO("reproduce: policy " << spec << ", threads " << n << ", tiles 5x6, image 40x30, throw on call " << k);
        auto policy = policies::builtin_registry().create(spec);
        SyntheticRenderer bad(40, 30, CostShape::uniform, 5);
        bad.set_throw_on_call(k);
        bad.set_band_delay_us(20);
        sched::Trace trace;
        test::CountingObserver obs;
        CHECK_THROWS_WITH(ex.run(*policy, bad, tiles, trace, &obs),
                          Contains("synthetic failure on call " + std::to_string(k)));
        // every worker has stopped: nothing is inside the renderer, and nothing starts later
        CHECK(bad.active() == 0);
        const auto calls = bad.calls();
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        CHECK(bad.calls() == calls);
        CHECK(trace.failed);
        CHECK_THAT(trace.failure, Contains("synthetic failure"));
        CHECK(obs.check() == "");
        CHECK(test::check_trace(trace, 40, 30, /*expect_complete=*/false) == "");
        for (const auto& t : trace.tasks)
          if (!t.rect.empty()) CHECK(t.start_s <= trace.failure_s);  // no rect starts after the failure is seen
        // the executor is usable for the next frame
        SyntheticRenderer good(40, 30, CostShape::uniform, 5);
        const auto next = ex.run(*policy, good, tiles);
        CHECK(good.check_exactly_once() == "");
        CHECK_FALSE(next.failed);
      }
    }
  }
}
