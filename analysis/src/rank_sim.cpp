#include "parz/analysis/rank_sim.hpp"

#include "parz/distributed/messages.hpp"

#include <algorithm>
#include <queue>

namespace parz::analysis {

using dist::batch_bytes;
using dist::request_bytes;
using dist::result_bytes;

sched::Trace merge_rank_traces(const std::vector<RankTrace>& ranks, int threads_per_rank, const std::string& policy) {
  sched::Trace tr;
  tr.policy = policy;
  tr.threads = static_cast<int>(ranks.size()) * threads_per_rank;
  for (std::size_t r = 0; r < ranks.size(); ++r) {
    const int base = static_cast<int>(r) * threads_per_rank;
    for (int w = 0; w < threads_per_rank; ++w) {
      std::vector<sched::TaskRecord> mine;
      for (const auto& t : ranks[r].tasks)
        if (t.worker == w) mine.push_back(t);
      std::stable_sort(mine.begin(), mine.end(), [](const auto& a, const auto& b) { return a.start_s < b.start_s; });
      for (auto t : mine) {
        t.worker = base + w;
        t.id = tr.tasks.size();
        tr.work_end_s = std::max(tr.work_end_s, t.end_s);
        tr.tasks.push_back(t);
      }
    }
    for (auto e : ranks[r].events) {
      e.worker += base;
      if (e.other >= 0) e.other += base;
      tr.events.push_back(e);
    }
  }
  std::stable_sort(tr.events.begin(), tr.events.end(), [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  tr.work_begin_s = tr.prepare_s = 0;
  tr.idle = sched::idle_spans(tr.tasks, tr.threads, 0, tr.work_end_s);
  return tr;
}

RankSimResult simulate_ranks(const std::function<std::unique_ptr<sched::Policy>()>& make_policy,
                             const dist::RankPlan& plan, const Profile& profile, std::span<const sched::Rect> tiles,
                             int ranks, int threads, const LatencyModel& latency, const SimOptions& options) {
  const auto R = static_cast<std::size_t>(ranks);
  RankSimResult out;
  out.rank_end_s.assign(R, 0.0);
  out.rank_busy_s.assign(R, 0.0);
  out.rank_tiles.assign(R, 0);
  out.rank_messages.assign(R, 0);
  out.rank_bytes.assign(R, 0);
  std::vector<std::unique_ptr<sched::Policy>> policy(R);
  for (auto& p : policy) p = make_policy();
  std::vector<RankTrace> parts(R);
  std::vector<std::uint64_t> pixels(R, 0);
  auto send = [&](std::size_t r, std::uint64_t bytes) {
    ++out.rank_messages[r];
    out.rank_bytes[r] += bytes;
    return latency.time(bytes);
  };
  // renders `idx` on rank r from its clock on: one simulated frame of its policy
  auto render = [&](std::size_t r, const std::vector<std::size_t>& idx) {
    if (idx.empty()) return;
    std::vector<sched::Rect> rects;
    for (const auto i : idx) {
      rects.push_back(tiles[i]);
      pixels[r] += static_cast<std::uint64_t>(tiles[i].area());
    }
    const sched::Trace tr = simulate(*policy[r], profile, rects, threads, options);
    const double off = out.rank_end_s[r] - tr.work_begin_s;
    for (auto t : tr.tasks) {
      t.start_s += off;
      t.end_s += off;
      out.rank_busy_s[r] += t.end_s - t.start_s;
      parts[r].tasks.push_back(t);
    }
    for (auto e : tr.events) {
      e.t_s += off;
      parts[r].events.push_back(e);
    }
    out.rank_end_s[r] += tr.work_end_s - tr.work_begin_s;
    out.rank_tiles[r] += idx.size();
  };
  for (std::size_t r = 0; r < R; ++r) render(r, plan.initial[r]);
  // the pool: each rank, when its clock says it is free, takes the next batch (rank 0 from
  // memory, the others by a request and a reply); ties go to the lower rank
  if (!plan.pool.empty()) {
    using Free = std::pair<double, std::size_t>;
    std::priority_queue<Free, std::vector<Free>, std::greater<>> free;
    for (std::size_t r = 0; r < R; ++r) free.push({out.rank_end_s[r], r});
    std::size_t next = 0;
    const bool remote = R > 1;
    while (!free.empty()) {
      const auto [t, r] = free.top();
      free.pop();
      std::vector<std::size_t> batch;
      for (; next < plan.pool.size() && batch.size() < plan.batch * static_cast<std::size_t>(threads); ++next)
        batch.push_back(plan.pool[next]);
      if (r != 0 && remote) {  // round trip: the request, then the batch (empty: no more)
        out.rank_end_s[r] = t + send(r, request_bytes());
        out.rank_end_s[r] += latency.time(batch_bytes(batch.size()));
        ++out.rank_messages[0];
        out.rank_bytes[0] += batch_bytes(batch.size());
      }
      if (batch.empty()) continue;  // this rank is done
      render(r, batch);
      free.push({out.rank_end_s[r], r});
    }
  }
  // merged trace and the gather: rank 0 receives rank 1's results, then rank 2's, ...
  double t0 = out.rank_end_s[0];
  for (std::size_t r = 1; r < R; ++r) {
    const std::uint64_t head = result_bytes(parts[r].tasks.size(), out.rank_tiles[r], 0, parts[r].events.size());
    const double arrive = out.rank_end_s[r] + send(r, head) + send(r, pixels[r] * 4 * sizeof(float));
    t0 = std::max(t0, arrive);
  }
  out.frame_s = t0;
  out.trace = merge_rank_traces(parts, threads, policy.empty() ? "" : policy[0]->name());
  out.trace.frame_s = out.frame_s;
  out.makespan_s = out.trace.work_end_s;
  for (std::size_t r = 0; r < R; ++r) {
    out.messages += out.rank_messages[r];
    out.bytes += out.rank_bytes[r];
  }
  return out;
}

}  // namespace parz::analysis
