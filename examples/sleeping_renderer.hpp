// A tile renderer outside the kernel that only sleeps: a rect costs call_s plus the sum, over
// its pixels, of an uneven cost field (hot blobs, a ring and a faint background, centred on no
// tile grid). Sleeping threads need no core, so a 2-core machine runs it for real at 8..64
// workers and the simulator can be held to those runs (docs/simulator.md, "Renderers the model
// was not fitted on"). It fills no counter (why would it?). Its estimate_costs is one of:
//   proportional: the true cost of each rect, in microseconds (another unit than seconds);
//   nonlinear:    the square root of each rect's cost in nanoseconds: monotone, not
//                 proportional and not additive over pixels, as rough as a real estimate;
//   none:         no estimates at all.
// Header-only; needs parz::scheduling alone. Thread-safe: render only reads the field.
#pragma once
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>
#if defined(__linux__)
#include <sys/prctl.h>
#endif

#include "parz/base/error.hpp"
#include "parz/scheduling/renderer.hpp"

namespace parz_example {

enum class Estimates { proportional, nonlinear, none };

inline const char* estimates_name(Estimates e) {
  return e == Estimates::proportional ? "proportional" : e == Estimates::nonlinear ? "nonlinear" : "none";
}

class SleepingRenderer final : public parz::sched::TileRenderer {
 public:
  /// A width x height frame whose pixels' costs add up to frame_s seconds.
  SleepingRenderer(int width, int height, double frame_s, Estimates estimates, double call_s = 20e-6)
      : w_(width),
        h_(height),
        call_s_(call_s),
        estimates_(estimates),
        sat_(static_cast<std::size_t>(width + 1) * static_cast<std::size_t>(height + 1), 0.0) {
    if (width < 1 || height < 1 || !(frame_s > 0) || !(call_s >= 0))
      throw parz::UsageError("SleepingRenderer: a non-empty frame with a positive cost");
    struct Blob {
      double cx, cy, sigma, weight;
    };
    // in units of the frame's side, so that any size keeps the picture
    const Blob blobs[] = {
        {0.31, 0.27, 0.045, 9.0}, {0.69, 0.41, 0.09, 4.0}, {0.43, 0.77, 0.025, 14.0}, {0.83, 0.83, 0.06, 3.0}};
    std::vector<double> field(static_cast<std::size_t>(width) * height);
    double total = 0;
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x) {
        const double u = (x + 0.5) / width, v = (y + 0.5) / height;
        double c = 0.05;  // the background: a little everywhere
        for (const auto& b : blobs)
          c += b.weight * std::exp(-((u - b.cx) * (u - b.cx) + (v - b.cy) * (v - b.cy)) / (2 * b.sigma * b.sigma));
        const double r = std::hypot(u - 0.52, v - 0.48);  // a thin ring: thin bands see it
        c += 2.5 * std::exp(-(r - 0.33) * (r - 0.33) / (2 * 0.008 * 0.008));
        field[static_cast<std::size_t>(y) * width + x] = c;
        total += c;
      }
    for (double& c : field) c *= frame_s / total;
    for (int y = 0; y < height; ++y) {
      double row = 0;
      for (int x = 0; x < width; ++x) {
        row += field[static_cast<std::size_t>(y) * width + x];
        at(x + 1, y + 1) = at(x + 1, y) + row;
      }
    }
  }

  /// What `rect` truly costs, in seconds, without the call.
  double cost_s(const parz::sched::Rect& r) const {
    const int x0 = std::clamp(r.x0, 0, w_), x1 = std::clamp(r.x1, 0, w_), y0 = std::clamp(r.y0, 0, h_),
              y1 = std::clamp(r.y1, 0, h_);
    if (x1 <= x0 || y1 <= y0) return 0;
    return std::max(0.0, at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0));
  }

  parz::sched::Counters render(const parz::sched::Rect& rect) override {
    sleep_for(call_s_ + cost_s(rect));
    return {};
  }

  std::vector<double> estimate_costs(std::span<const parz::sched::Rect> rects) override {
    std::vector<double> out;
    if (estimates_ == Estimates::none) return out;
    out.reserve(rects.size());
    for (const auto& r : rects)
      out.push_back(estimates_ == Estimates::proportional ? 1e6 * cost_s(r) : std::sqrt(1e9 * cost_s(r)));
    return out;
  }

 private:
  /// Sleeps to an absolute deadline (an interrupted sleep goes on to the same one), with this
  /// thread's timer slack at 1 ns: the default 50 us would be a third of a small tile's cost.
  static void sleep_for(double seconds) {
#if defined(__linux__)
    thread_local const bool slack = prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL) == 0;
    (void)slack;
#endif
    timespec t{};
    clock_gettime(CLOCK_MONOTONIC, &t);
    const auto ns = static_cast<std::int64_t>(t.tv_nsec) + static_cast<std::int64_t>(std::llround(seconds * 1e9));
    t.tv_sec += static_cast<time_t>(ns / 1000000000);
    t.tv_nsec = static_cast<long>(ns % 1000000000);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, nullptr) == EINTR) {}
  }
  double& at(int x, int y) { return sat_[static_cast<std::size_t>(y) * (w_ + 1) + x]; }
  double at(int x, int y) const { return sat_[static_cast<std::size_t>(y) * (w_ + 1) + x]; }

  int w_, h_;
  double call_s_;
  Estimates estimates_;
  std::vector<double> sat_;
};

}  // namespace parz_example
