// The simulator (design §5): runs the registry's policy objects themselves in virtual time,
// through a FrameContext whose clock is virtual and whose run_task charges a cost profile's
// model instead of rendering. Nothing is rewritten for simulation: a new policy that keeps the
// FrameContext contract (waits through wait(), hand-offs through spawn()) is simulated as is.
//
// How it runs: each virtual worker is an OS thread (from a pool kept across runs), but only
// one runs at a time: the one with the earliest virtual time holds the turn (a baton passed
// through semaphores), so the policy's own mutexes are never contended and every run is deterministic for a seed. A
// worker gives up the turn when it charges time (a band of a task), blocks in wait(), or has
// nothing to steal. spawn() follows a model of TBB's work stealing (docs/simulator.md): each
// worker has a deque, takes its own newest task, and when out of work steals the oldest task
// of a victim drawn uniformly (seeded) among the workers that have some, paying steal_s.
//
// Thread-safety: one simulate() call per Policy object at a time; calls on different
// policies may run concurrently.
#pragma once
#include <atomic>
#include <stdexcept>
#include <cstdint>
#include <span>

#include "parz/analysis/cost_model.hpp"
#include "parz/scheduling/policy.hpp"
#include "parz/scheduling/renderer.hpp"

namespace parz::analysis {

struct SimOptions {
  std::uint64_t seed = 1;  ///< victim choice of the stealing model
  double steal_s = 2e-6;   ///< virtual seconds a successful steal costs the thief
  /// Framework seconds per task outside the renderer; < 0: the profile's task_overhead_s.
  double task_overhead_s = -1;
  /// Relative noise on each band's price: the profile's price times 1 + jitter * u, u drawn
  /// uniformly in [-1, 1) from a stream of its own (seeded by `seed`, so the victim choice of
  /// a run without jitter is unchanged). 0 (the default): the profile's prices exactly. A
  /// policy whose decisions hang on timing (which worker is idle when a task passes its time
  /// stamp) can turn a change of a fraction of a per cent into another schedule; runs at
  /// several seeds with jitter show the spread one deterministic run hides (docs/simulator.md).
  double jitter = 0;
  /// How the profile's synchronisation costs are charged (Profile::sync, when measured;
  /// sync_model.hpp): worker k of a frame begins start_offset_s late, and the k-th worker
  /// blocked in FrameContext::wait (in blocking order, counting those whose condition still
  /// fails: the executor wakes them all, and they take the policy's mutex in turn) resumes
  /// wake_delay_s after a notify_all. off: workers start together and resume at once.
  SyncCharge synchronisation = SyncCharge::machine;
};

/// Simulate one frame of `policy` on `threads` virtual workers (1..1024) over `tiles`, priced
/// by `profile`. The trace has the real executor's shape; times are virtual seconds. Throws
/// InternalError (a std::logic_error) if the policy deadlocks (every worker blocked) or breaks the contract.
sched::Trace simulate(sched::Policy& policy, const Profile& profile, std::span<const sched::Rect> tiles, int threads,
                      const SimOptions& options = {}, sched::Observer* observer = nullptr);

/// A renderer for emulation: it sleeps `scale` times the profile's predicted cost of each band
/// (to an absolute deadline, so that sleep overshoot does not accumulate) and returns the
/// predicted counters. Run it under an executor whose clock runs `scale` times slower
/// (Executor::set_clock_scale), as emulate() does, so that policies' time stamps and the
/// trace read in the profile's seconds.
class EmulatedRenderer final : public sched::TileRenderer {
 public:
  /// `cancel` (optional): when it becomes true, the band being slept ends within 50 ms and
  /// render throws Cancelled.
  EmulatedRenderer(const Profile& profile, double scale, const std::atomic<bool>* cancel = nullptr)
      : profile_(profile), scale_(scale), cancel_(cancel) {}
  sched::Counters render(const sched::Rect& rect) override;
  /// Each band sleeps the profile's price of that band in its task (Profile::predict_band_s).
  sched::Counters render_bands(const sched::Rect& rect, sched::BandSource& bands) override;
  std::vector<double> estimate_costs(std::span<const sched::Rect> rects) override;

 private:
  void sleep_for_model(double seconds);
  const Profile& profile_;
  double scale_;
  const std::atomic<bool>* cancel_;
};

/// Thrown out of an emulated frame (and between the cases of a study) once its cancel flag
/// is set: a caller's Ctrl-C, honoured within about 50 ms of model sleep.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

/// Emulation runs one real thread per worker, all sleeping: at most this many.
inline constexpr int kMaxEmulatedThreads = 256;

/// Emulation (design §5): the real executor and `policy` on `threads` real threads (1..256)
/// with an EmulatedRenderer, its clock slowed by `scale`; one warm-up frame (the arena's threads
/// start and sleep once, under a policy of its own, so that `policy` meets the measured frame as
/// a simulated single frame does), then the measured one, whose trace is returned in model seconds.
/// `cancel` (optional) stops the frame early with Cancelled (see EmulatedRenderer).
sched::Trace emulate(sched::Policy& policy, const Profile& profile, std::span<const sched::Rect> tiles, int threads,
                     double scale, const std::atomic<bool>* cancel = nullptr);

}  // namespace parz::analysis
