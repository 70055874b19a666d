// The Mandelbrot tile renderer of examples/mandelbrot_tiles.cpp: a renderer outside the kernel
// whose cost is very uneven across tiles (up to 2000 iterations a pixel). It counts its
// iterations as `points` and gives no cost estimates. Header-only; needs parz::scheduling.
#pragma once
#include <complex>
#include <cstdint>
#include <vector>

#include "parz/scheduling/renderer.hpp"

namespace parz_example {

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

}  // namespace parz_example
