#include "trace_check.hpp"

#include <algorithm>
#include <map>
#include <vector>

namespace parz::test {

std::string check_trace(const sched::Trace& trace, int width, int height, bool expect_complete) {
  std::vector<int> cover(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), 0);
  std::map<int, std::vector<const sched::TaskRecord*>> by_worker;
  for (const auto& t : trace.tasks) {
    if (t.worker < 0 || t.worker >= trace.threads)
      return "task on worker " + std::to_string(t.worker) + " outside 0.." + std::to_string(trace.threads - 1);
    if (t.end_s < t.start_s) return "task ends before it starts: " + sched::to_string(t.rect);
    const sched::Rect& r = t.rect;
    if (!r.empty()) {
      if (r.x0 < 0 || r.y0 < 0 || r.x1 > width || r.y1 > height)
        return "rendered rect " + sched::to_string(r) + " outside the image";
      if (r.x0 != t.assigned.x0 || r.x1 != t.assigned.x1 || r.y0 != t.assigned.y0 || r.y1 > t.assigned.y1)
        return "rendered rect " + sched::to_string(r) + " is not a prefix of its task " + sched::to_string(t.assigned);
      for (int y = r.y0; y < r.y1; ++y)
        for (int x = r.x0; x < r.x1; ++x)
          if (++cover[static_cast<std::size_t>(y) * width + x] > 1)
            return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ") in two rendered rects, the second " +
                   sched::to_string(r);
    }
    by_worker[t.worker].push_back(&t);
  }
  if (expect_complete)
    for (int y = 0; y < height; ++y)
      for (int x = 0; x < width; ++x)
        if (cover[static_cast<std::size_t>(y) * width + x] != 1)
          return "pixel (" + std::to_string(x) + "," + std::to_string(y) + ") in no rendered rect";
  for (auto& [w, tasks] : by_worker) {
    std::sort(tasks.begin(), tasks.end(), [](auto a, auto b) { return a->start_s < b->start_s; });
    for (std::size_t i = 1; i < tasks.size(); ++i)
      if (tasks[i]->start_s < tasks[i - 1]->end_s)
        return "overlapping tasks on worker " + std::to_string(w) + ": " + sched::to_string(tasks[i - 1]->assigned) +
               " and " + sched::to_string(tasks[i]->assigned);
  }
  for (const auto& s : trace.idle)
    if (s.end_s < s.start_s || s.worker < 0 || s.worker >= trace.threads) return "bad idle span";
  return {};
}

std::string CountingObserver::check() const {
  std::lock_guard l(mu_);
  if (duplicate_) return "a task id was started or ended twice";
  if (started_ != ended_)
    return std::to_string(started_.size()) + " tasks started but " + std::to_string(ended_.size()) + " ended";
  if (frames_ended_ != 1) return "frame ended " + std::to_string(frames_ended_) + " times";
  return {};
}

}  // namespace parz::test
