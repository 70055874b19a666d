// What the real executor pays to synchronise its workers, measured as a function of P, so
// that the simulator can charge it where the executor pays it (docs/simulator.md
// "Synchronisation priced"). Two costs, measured with the real executor and a policy that
// renders nothing:
//   start: the workers of a frame do not start together (the pool wakes its threads one after
//     another, faster as woken threads wake others); the k-th to enter its loop (k = 0 ..
//     P-1) does so start_s(k / (P-1)) after the first, a curve measured at 9 points;
//   wake-up: a worker blocked in FrameContext::wait resumes after notify_all, the k-th of
//     those woken at wake_s + k * wake_step_s after the call.
// A third, the steal, is SimOptions::steal_s. Renderer-independent; immutable once measured.
#pragma once
#include <nlohmann/json.hpp>

#include <vector>

namespace parz::analysis {

struct SyncCosts {
  static constexpr int kStartPoints = 9;  ///< start_s at k / (P-1) = 0, 1/8, ..., 1
  int threads = 0;
  /// When the workers' loops begin after the first's, at fractions 0, 1/8, .., 1 of them
  /// (increasing; empty: together)
  std::vector<double> start_s;
  double wake_s = 0;        ///< the first woken waiter resumes this long after notify_all
  double wake_step_s = 0;   ///< each further woken waiter this much later
};

class SyncModel {
 public:
  /// Measured at these worker counts, increasing (empty: not measured, nothing charged).
  std::vector<SyncCosts> at;
  bool measured() const { return !at.empty(); }
  /// The costs at P workers: interpolated in log2 P between measured counts, held at the
  /// ends (P = 1 pays nothing: no other worker to start or wake).
  SyncCosts costs(int threads) const;
  /// Seconds after the frame's first worker that the k-th worker begins (k = 0 .. P-1): the
  /// start curve at P read at k / (P-1), linearly between its points.
  double start_offset_s(int threads, int k) const;
  /// Seconds after notify_all that the k-th waiter it wakes resumes.
  double wake_delay_s(int threads, int k) const {
    const auto c = costs(threads);
    return c.wake_s + k * c.wake_step_s;
  }
  nlohmann::json to_json() const;
  /// Throws std::invalid_argument naming the key.
  static SyncModel from_json(const nlohmann::json& j);
};

/// Measure on this machine with the real executor: `repeat` frames at each worker count
/// (2..1024, increasing), each cost the median over the frames. Takes about 10 ms a frame.
SyncModel measure_sync(const std::vector<int>& threads = {2, 4, 8, 16, 32, 64}, int repeat = 7);

}  // namespace parz::analysis
