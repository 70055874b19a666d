// Another tile renderer scheduled by parzsweep's policies: a Mandelbrot image whose cost is
// very uneven across tiles. Prints each policy's makespan over its lower bound.
#include <complex>
#include <cstdio>
#include <vector>

#include "parz/policies/builtin.hpp"
#include "parz/scheduling/executor.hpp"

class Mandelbrot final : public parz::sched::TileRenderer {
 public:
  Mandelbrot(int w, int h) : w_(w), h_(h), iters_(static_cast<std::size_t>(w) * h) {}
  parz::sched::Counters render(const parz::sched::Rect& r) override {
    parz::sched::Counters c;
    for (int y = r.y0; y < r.y1; ++y)
      for (int x = r.x0; x < r.x1; ++x) {
        const std::complex<double> z0(-2.0 + 2.6 * x / w_, -1.2 + 2.4 * y / h_);
        std::complex<double> z = 0;
        int i = 0;
        while (i < 2000 && std::norm(z) < 4) z = z * z + z0, ++i;
        iters_[static_cast<std::size_t>(y) * w_ + x] = i;
        c.points += static_cast<std::uint64_t>(i);
      }
    return c;
  }

 private:
  int w_, h_;
  std::vector<int> iters_;
};

int main() {
  const int w = 320, h = 240;
  const auto tiles = parz::sched::make_tiles(w, h, parz::sched::TileSpec::by_count(8, 8));
  parz::sched::Executor ex(2);
  for (const auto& name : parz::policies::builtin_registry().names()) {
    Mandelbrot m(w, h);
    auto policy = parz::policies::builtin_registry().create(name);
    const auto trace = ex.run(*policy, m, tiles);
    double work = 0, longest = 0;
    for (const auto& t : trace.tasks) {
      work += t.end_s - t.start_s;
      longest = std::max(longest, t.end_s - t.start_s);
    }
    const double lb = std::max(work / trace.threads, longest);
    std::printf("%-18s makespan %.2f ms, makespan/LB %.3f, %zu tasks\n", name.c_str(),
                1e3 * (trace.work_end_s - trace.work_begin_s), (trace.work_end_s - trace.work_begin_s) / lb,
                trace.tasks.size());
  }
}
