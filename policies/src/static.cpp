// static: worker w renders the w-th of P equal contiguous blocks of tiles (row-major order).
// No balancing at all: the baseline every dynamic policy is measured against.
#include "infos.hpp"

namespace parz::policies {
namespace {

class StaticPolicy final : public sched::Policy {
 public:
  std::string name() const override { return "static"; }
  void run(sched::FrameContext& ctx) override {
    const auto tiles = ctx.tiles();
    const std::size_t n = tiles.size();
    const auto p = static_cast<std::size_t>(ctx.threads());
    ctx.run_workers([&](int w) {
      const auto uw = static_cast<std::size_t>(w);
      for (std::size_t i = n * uw / p; i < n * (uw + 1) / p && !ctx.cancelled(); ++i) ctx.run_task(w, tiles[i]);
    });
  }
};

}  // namespace

sched::PolicyInfo detail::static_info() {
  return {"static",
          "equal contiguous blocks of tiles per worker, fixed before the frame; no balancing",
          {},
          "one tile; never splits",
          "yes: tile i goes to worker floor(i * P / n)",
          "no shared state; each worker reads only its own block",
          "baseline",
          [](const sched::ParamValues&) { return std::make_unique<StaticPolicy>(); },
          {.deterministic = true, .stress = {}}};
}

}  // namespace parz::policies
