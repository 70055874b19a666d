// Checks every frame's trace must pass, whatever the policy: rendered rects disjoint and
// covering the image, no overlapping spans on a worker, worker ids in range, every started
// task ended. Returns "" or a description of the first violation.
#pragma once
#include <mutex>
#include <set>
#include <string>

#include "parz/scheduling/trace.hpp"

namespace parz::test {

std::string check_trace(const sched::Trace& trace, int width, int height, bool expect_complete = true);

/// Counts task starts and ends as they are reported (thread-safe).
class CountingObserver final : public sched::Observer {
 public:
  void on_task_start(int, std::uint64_t id, const sched::Rect&, double) override {
    std::lock_guard l(mu_);
    if (!started_.insert(id).second) duplicate_ = true;
  }
  void on_task_end(const sched::TaskRecord& t) override {
    std::lock_guard l(mu_);
    if (!ended_.insert(t.id).second) duplicate_ = true;
  }
  void on_frame_end(const sched::Trace&) override { ++frames_ended_; }
  /// "" when every started task ended exactly once and the frame ended once.
  std::string check() const;
  void reset() {
    started_.clear();
    ended_.clear();
    duplicate_ = false;
    frames_ended_ = 0;
  }

 private:
  mutable std::mutex mu_;
  std::set<std::uint64_t> started_, ended_;
  bool duplicate_ = false;
  int frames_ended_ = 0;
};

}  // namespace parz::test
