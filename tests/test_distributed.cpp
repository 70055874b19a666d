// Rank-level strategies (parz::distributed): plans cover every tile exactly once at any rank
// count, each strategy does what its description says, specs are checked like policies'.
#include <algorithm>
#include <catch2/catch.hpp>
#include <numeric>

#include "parz/distributed/strategy.hpp"
#include "parz/scheduling/rect.hpp"

using namespace parz;
using Catch::Contains;

namespace {
std::vector<sched::Rect> strip(int n) {  // n tiles of 1x1
  std::vector<sched::Rect> t;
  for (int i = 0; i < n; ++i) t.push_back({i, 0, i + 1, 1});
  return t;
}
}  // namespace

TEST_CASE("rank strategies: every plan covers every tile exactly once", "[unit][distributed]") {
  const auto& reg = dist::builtin_strategies();
  CHECK(reg.names() == std::vector<std::string>{"static", "dynamic", "cost-lpt"});
  for (const auto& info : reg.all()) {
    CHECK_FALSE(info.description.empty());
    CHECK_FALSE(info.origin.empty());
    for (int n : {0, 1, 7, 64, 101})
      for (int r : {1, 2, 3, 4, 9, 200}) {
        INFO(info.name << " tiles " << n << " ranks " << r);
        std::vector<double> est(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) est[static_cast<std::size_t>(i)] = (i * 37) % 11;  // uneven, with zeros
        const auto plan = reg.resolve(info.name).plan(strip(n), est, r);
        CHECK(plan.initial.size() == static_cast<std::size_t>(r));
        CHECK(plan.batch >= 1);
        CHECK(dist::plan_covers(plan, static_cast<std::size_t>(n)));
      }
  }
}

TEST_CASE("rank strategies: static blocks, dynamic batches, LPT on estimates", "[unit][distributed]") {
  const auto& reg = dist::builtin_strategies();
  const auto tiles = strip(10);
  const auto st = reg.resolve("static").plan(tiles, {}, 3);
  CHECK(st.pool.empty());
  CHECK(st.initial[0] == std::vector<std::size_t>{0, 1, 2});  // contiguous, in order
  CHECK(st.initial[1] == std::vector<std::size_t>{3, 4, 5});
  CHECK(st.initial[2] == std::vector<std::size_t>{6, 7, 8, 9});
  const auto dy = reg.resolve("dynamic:batch=3").plan(tiles, {}, 4);
  CHECK(dy.batch == 3);
  for (const auto& l : dy.initial) CHECK(l.empty());
  std::vector<std::size_t> all(10);
  std::iota(all.begin(), all.end(), std::size_t{0});
  CHECK(dy.pool == all);  // served in list order
  // LPT: estimates 9, 1, 1, 1, 8, 1, 1, 1, 7, 1; reserve 0 places everything
  const std::vector<double> est = {9, 1, 1, 1, 8, 1, 1, 1, 7, 1};
  const auto lpt = reg.resolve("cost-lpt:reserve=0").plan(tiles, est, 3);
  CHECK(lpt.pool.empty());
  std::vector<double> load;
  for (const auto& l : lpt.initial) {
    double s = 0;
    for (auto i : l) s += est[i];
    load.push_back(s);
  }
  // the three large tiles go to different ranks; the small ones even the loads out
  CHECK(*std::max_element(load.begin(), load.end()) - *std::min_element(load.begin(), load.end()) <= 1);
  // the default keeps the smallest fifth of the estimated work back, served largest first
  const auto res = reg.resolve("cost-lpt").plan(tiles, est, 3);
  CHECK_FALSE(res.pool.empty());
  double pooled = 0;
  for (auto i : res.pool) {
    pooled += est[i];
    CHECK(est[i] == 1);
  }
  CHECK(pooled <= 0.2 * 31 + 1);
}

TEST_CASE("rank strategies: unknown names and parameters are refused with what is valid",
          "[unit][distributed][errors]") {
  const auto& reg = dist::builtin_strategies();
  CHECK_THROWS_WITH(reg.resolve("round-robin"),
                    Contains("unknown rank strategy 'round-robin'") && Contains("static, dynamic, cost-lpt"));
  CHECK_THROWS_WITH(reg.resolve("dynamic:batch=0"), Contains("strategy 'dynamic'") && Contains("batch"));
  CHECK_THROWS_WITH(reg.resolve("dynamic:size=2"), Contains("unknown parameter 'size'"));
  CHECK_THROWS_WITH(reg.resolve("cost-lpt:reserve=2"), Contains("reserve"));
  CHECK_THROWS_WITH(reg.resolve("static:"), Contains("nothing after ':'"));
  CHECK(reg.resolve("dynamic").spec() == "dynamic:batch=4");
  CHECK(reg.resolve("static").spec() == "static");
}
