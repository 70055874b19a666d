// docs/extending.md, "A renderer": the smallest tile renderer parzsweep evaluates. It runs
// every built-in policy for real on 2 threads, measures its cost profile, and simulates every
// policy at 64 workers. Needs only the installed parz::scheduling, policies and analysis.
#include <cmath>
#include <cstdio>
#include <span>
#include <vector>

#include "parz/analysis/metrics.hpp"
#include "parz/analysis/profile.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"

namespace sched = parz::sched;

// Each pixel sums a few sines, more of them further right: work that is uneven across tiles.
class RampRenderer final : public sched::TileRenderer {
 public:
  RampRenderer(int width, int height) : width_(width), pixels_(static_cast<std::size_t>(width) * height) {}

  // Called concurrently from the workers, always on disjoint rects: write only their pixels.
  sched::Counters render(const sched::Rect& rect) override {
    sched::Counters c;
    for (int y = rect.y0; y < rect.y1; ++y)
      for (int x = rect.x0; x < rect.x1; ++x) {
        double v = 0;
        for (int i = 0; i < steps(x); ++i) v += std::sin(1e-3 * i + y);
        pixels_[static_cast<std::size_t>(y) * width_ + x] = v;
        c.segments += steps(x);  // the renderer's own count of its work
      }
    return c;
  }

  // Optional: what each rect will cost, in any unit (priority-points and the profile use it).
  std::vector<double> estimate_costs(std::span<const sched::Rect> rects) override {
    std::vector<double> out;
    for (const auto& r : rects) {
      double sum = 0;
      for (int x = r.x0; x < r.x1; ++x) sum += steps(x);
      out.push_back(sum * r.height());
    }
    return out;
  }

 private:
  static int steps(int x) { return 4 + x / 4; }
  int width_;
  std::vector<double> pixels_;
};

int main() {
  const int width = 256, height = 128;
  RampRenderer renderer(width, height);
  const auto tiles = sched::make_tiles(width, height, sched::TileSpec::by_count(8, 4));
  const auto& registry = parz::policies::builtin_registry();

  sched::Executor executor(2);  // real threads
  for (const auto& name : registry.names()) {
    auto policy = registry.create(name);
    const auto m = parz::analysis::frame_metrics(executor.run(*policy, renderer, tiles));
    std::printf("%-18s real,      P = 2:  makespan %7.3f ms\n", name.c_str(), 1e3 * m.makespan_s);
  }

  // What any rect costs on one thread, fitted and checked on tiles it was not fitted on ...
  const auto profile = parz::analysis::measure_profile(renderer, width, height, {});
  if (!profile.model_warning().empty()) std::printf("model: %s\n", profile.model_warning().c_str());
  // ... then every policy in virtual time, at a worker count this machine may not have
  for (const auto& name : registry.names()) {
    auto policy = registry.create(name);
    const auto m = parz::analysis::frame_metrics(parz::analysis::simulate(*policy, profile, tiles, 64));
    std::printf("%-18s simulated, P = 64: makespan %7.3f ms\n", name.c_str(), 1e3 * m.makespan_s);
  }
}
