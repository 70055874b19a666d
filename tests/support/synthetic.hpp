// A synthetic tile renderer for scheduling tests and benchmarks: it counts visits per pixel
// (atomically), burns a configurable cost per pixel, can sleep or spin per band, and can throw
// on its k-th call. Randomness is seeded from (seed, rect), never from a thread.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "parz/scheduling/renderer.hpp"

namespace parz::test {

enum class CostShape { uniform, skewed, random };
std::string to_string(CostShape s);

class SyntheticRenderer final : public sched::TileRenderer {
 public:
  /// Per-pixel cost in spin units. skewed: `hot` holds 90% of the total work.
  SyntheticRenderer(int width, int height, CostShape shape, std::uint64_t seed, sched::Rect hot = {});

  sched::Counters render(const sched::Rect& rect) override;
  std::vector<double> estimate_costs(std::span<const sched::Rect> rects) override;

  /// Spin this many microseconds (0..max) per call, pseudo-random from (seed, rect).
  void set_band_delay_us(int max_us) { delay_us_ = max_us; }
  /// Sleep (instead of spinning) `ns_per_unit` nanoseconds per cost unit.
  void set_sleep_ns_per_unit(double ns) { sleep_ns_ = ns; }
  /// Throw std::runtime_error on the k-th call to render (1-based); 0 disables.
  void set_throw_on_call(std::uint64_t k) { throw_on_ = k; }

  int width() const { return w_; }
  int height() const { return h_; }
  int visits(int x, int y) const { return visits_[static_cast<std::size_t>(y) * w_ + x].load(); }
  /// "" when every pixel was visited exactly once, else the first offending pixel.
  std::string check_exactly_once() const;
  void reset_visits();
  std::uint64_t calls() const { return calls_.load(); }
  int active() const { return active_.load(); }
  double total_cost() const;

 private:
  int w_, h_;
  std::uint64_t seed_;
  std::vector<std::uint32_t> cost_;
  std::unique_ptr<std::atomic<int>[]> visits_;
  int delay_us_ = 0;
  double sleep_ns_ = 0;
  std::uint64_t throw_on_ = 0;
  std::atomic<std::uint64_t> calls_{0};
  std::atomic<int> active_{0};
};

std::uint64_t mix64(std::uint64_t x);

}  // namespace parz::test
