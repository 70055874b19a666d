// docs/extending.md, "A policy": a policy of one's own (the last tile first), registered
// beside the built-in ones, run on real threads and in virtual time through the same
// registry, with the framework's check that it rendered every pixel exactly once.
#include <cstdio>
#include <memory>
#include <mutex>
#include <vector>

#include "parz/analysis/metrics.hpp"
#include "parz/analysis/profile.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"

namespace sched = parz::sched;

class LastFirstPolicy final : public sched::Policy {
 public:
  std::string name() const override { return "last-first"; }
  void run(sched::FrameContext& ctx) override {
    std::mutex mu;  // guards `stack`; never held across run_task
    std::vector<sched::Rect> stack(ctx.tiles().begin(), ctx.tiles().end());
    ctx.run_workers([&](int worker) {
      while (!ctx.cancelled()) {
        sched::Rect rect;
        {
          std::lock_guard lock(mu);
          if (stack.empty()) return;
          rect = stack.back();
          stack.pop_back();
        }
        ctx.run_task(worker, rect);  // the framework times it and records it in the trace
      }
    });
  }
};

sched::PolicyInfo last_first_info() {
  sched::PolicyInfo info;
  info.name = "last-first";
  info.description = "one shared stack of tiles: an idle worker takes the last one left";
  info.granularity = "one tile; never splits";
  info.determinism = "no: which worker gets a tile depends on timing";
  info.locking = "one std::mutex held only to pop the stack";
  info.origin = "docs/extending.md";
  info.make = [](const sched::ParamValues&) { return std::make_unique<LastFirstPolicy>(); };
  info.traits = {
      .bands = false, .splits = false, .deterministic = false, .keeps_state = false, .spawns = false, .stress = {}};
  return info;
}

// A renderer whose every pixel costs the same, counting how often each pixel is rendered.
class CountingRenderer final : public sched::TileRenderer {
 public:
  CountingRenderer(int width, int height) : width_(width), visits_(static_cast<std::size_t>(width) * height) {}
  sched::Counters render(const sched::Rect& rect) override {
    for (int y = rect.y0; y < rect.y1; ++y)
      for (int x = rect.x0; x < rect.x1; ++x) ++visits_[static_cast<std::size_t>(y) * width_ + x];
    return {};
  }
  bool each_pixel_once() const {
    for (int v : visits_)
      if (v != 1) return false;
    return true;
  }

 private:
  int width_;
  std::vector<int> visits_;
};

int main() {
  sched::Registry registry;  // the built-in policies and ours, by name
  parz::policies::register_builtin(registry);
  registry.add(last_first_info());

  const int width = 96, height = 64;
  const auto tiles = sched::make_tiles(width, height, sched::TileSpec::by_count(6, 4));
  CountingRenderer renderer(width, height);
  sched::Executor executor(2);
  auto policy = registry.create("last-first");
  const auto trace = executor.run(*policy, renderer, tiles);
  std::printf("last-first real, P = 2: %zu tasks, every pixel once: %s\n", trace.tasks.size(),
              renderer.each_pixel_once() ? "yes" : "NO");

  // in virtual time on a cost image (seconds per pixel, here 1 us each), at 16 workers
  const std::vector<double> costs(static_cast<std::size_t>(width) * height, 1e-6);
  const auto profile = parz::analysis::profile_from_costs(width, height, costs, 5e-6);
  const auto m = parz::analysis::frame_metrics(parz::analysis::simulate(*policy, profile, tiles, 16));
  std::printf("last-first simulated, P = 16: makespan %.3f ms (work %.3f ms)\n", 1e3 * m.makespan_s, 1e3 * m.work_s);
  return renderer.each_pixel_once() ? 0 : 1;
}
