// The simulator's rank level: one frame on R ranks x T threads, each rank's tiles
// scheduled by its own policy object in virtual time (simulate(), per list or batch), the
// rank plan's pool served by rank 0 under a message-latency model, and the results gathered
// on rank 0. What it models, and what it does not, is in docs/distributed.md.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <span>
#include <vector>

#include "parz/analysis/cost_model.hpp"
#include "parz/analysis/simulator.hpp"
#include "parz/distributed/strategy.hpp"
#include "parz/scheduling/policy.hpp"

namespace parz::analysis {

/// A message of b bytes takes per_message_s + b * per_byte_s from send to receipt (no
/// contention: rank 0 receives one message at a time, in the order the ranks' code posts them).
struct LatencyModel {
  double per_message_s = 20e-6;
  double per_byte_s = 1e-9;
  double time(std::uint64_t bytes) const { return per_message_s + static_cast<double>(bytes) * per_byte_s; }
};

struct RankSimResult {
  sched::Trace trace;     ///< worker r * T + w for worker w of rank r; virtual seconds
  double makespan_s = 0;  ///< last task's end (before the gather), as a real run's makespan
  double frame_s = 0;     ///< with the gather of every rank's pixels and trace on rank 0
  std::vector<double> rank_end_s, rank_busy_s;
  std::vector<std::uint64_t> rank_tiles, rank_messages, rank_bytes;
  std::uint64_t messages = 0, bytes = 0;
};

/// One rank's part of a distributed frame: workers numbered within the rank, times from the
/// frame's common start.
struct RankTrace {
  std::vector<sched::TaskRecord> tasks;
  std::vector<sched::Event> events;
};

/// The ranks' parts as one trace of ranks x threads_per_rank workers (worker r * T + w), tasks
/// grouped by worker in start order, events in time order, work from 0 to the last task's end
/// and the idle gaps between. frame_s is left to the caller (it is the gather's end).
sched::Trace merge_rank_traces(const std::vector<RankTrace>& ranks, int threads_per_rank, const std::string& policy);

/// `make_policy` builds one policy object per rank (they run concurrently in a real job).
RankSimResult simulate_ranks(const std::function<std::unique_ptr<sched::Policy>()>& make_policy,
                             const dist::RankPlan& plan, const Profile& profile, std::span<const sched::Rect> tiles,
                             int ranks, int threads, const LatencyModel& latency = {}, const SimOptions& options = {});

// The messages' layout and sizes are distributed/messages.hpp's, shared with the MPI engine.

}  // namespace parz::analysis
