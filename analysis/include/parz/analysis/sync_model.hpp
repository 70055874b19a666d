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
//
// The costs are the measuring machine's. Past its cores, the P workers measured were threads
// sharing fewer cores (oversubscribed: they wake one another in turn), which is what a run of
// P sleeping threads on that machine pays, not what a machine of P cores would: so a
// simulation charges them either as of min(P, cores) (SyncCharge::machine, the default: a
// machine with a core per worker, starting and waking as this one does with all its cores
// busy) or as measured at P (SyncCharge::oversubscribed: P threads on this machine's cores,
// as real runs of a sleeping renderer and emulations are).
#pragma once
#include <nlohmann/json.hpp>

#include <algorithm>
#include <string>
#include <vector>

namespace parz::analysis {

struct SyncCosts {
  static constexpr int kStartPoints = 9;  ///< start_s at k / (P-1) = 0, 1/8, ..., 1
  int threads = 0;
  /// When the workers' loops begin after the first's, at fractions 0, 1/8, .., 1 of them
  /// (increasing; empty: together)
  std::vector<double> start_s;
  double wake_s = 0;       ///< the first woken waiter resumes this long after notify_all
  double wake_step_s = 0;  ///< each further woken waiter this much later
  /// Seconds after the frame's first worker that the k-th of `threads` workers begins: this
  /// curve read at k / (threads-1), linearly between its points.
  double start_offset_s(int threads, int k) const;
  /// Seconds after notify_all that the k-th waiter it wakes resumes.
  double wake_delay_s(int k) const { return wake_s + k * wake_step_s; }
};

/// How a simulation charges a SyncModel (see the top of this file).
enum class SyncCharge { machine, oversubscribed, off };
const char* sync_charge_name(SyncCharge c);
/// "machine", "oversubscribed" or "off"; throws UsageError naming the valid ones.
SyncCharge parse_sync_charge(const std::string& text);

class SyncModel {
 public:
  /// Measured at these worker counts, increasing (empty: not measured, nothing charged).
  std::vector<SyncCosts> at;
  int cores = 0;  ///< the cores the measuring process could use (0: not recorded, taken as measured)
  /// The worker count whose costs a simulation of `threads` workers charges under `charge`.
  int charged_threads(int threads, SyncCharge charge) const {
    if (charge == SyncCharge::off) return 1;
    if (charge == SyncCharge::machine && cores > 0) return std::min(threads, std::max(cores, 2));
    return threads;
  }
  bool measured() const { return !at.empty(); }
  /// The costs at P workers: interpolated in log2 P between measured counts, held at the
  /// ends (P = 1 pays nothing: no other worker to start or wake).
  SyncCosts costs(int threads) const;
  /// costs(threads).start_offset_s(threads, k) and costs(threads).wake_delay_s(k).
  double start_offset_s(int threads, int k) const { return costs(threads).start_offset_s(threads, k); }
  double wake_delay_s(int threads, int k) const { return costs(threads).wake_delay_s(k); }
  nlohmann::json to_json() const;
  /// Throws InputError naming the key.
  static SyncModel from_json(const nlohmann::json& j);
};

/// Measure on this machine with the real executor: `repeat` frames at each worker count
/// (2..1024, increasing), each cost the median over the frames. Takes about 10 ms a frame.
SyncModel measure_sync(const std::vector<int>& threads = {2, 4, 8, 16, 32, 64}, int repeat = 7);
/// measure_sync() with its defaults, measured once per process and kept (the machine does not
/// change within it): what every profile a process measures stores. Thread-safe.
const SyncModel& machine_sync();

}  // namespace parz::analysis
