// fifo: the thesis's scheme (PARZSweep): one shared queue of tiles in row-major order under
// one lock; an idle worker takes the next tile first come, first served.
#include <deque>
#include <mutex>

#include "infos.hpp"

namespace parz::policies {
namespace {

class FifoPolicy final : public sched::Policy {
 public:
  std::string name() const override { return "fifo"; }
  void run(sched::FrameContext& ctx) override {
    std::mutex mu;  // the one lock: guards queue
    std::deque<sched::Rect> queue(ctx.tiles().begin(), ctx.tiles().end());
    ctx.run_workers([&](int w) {
      while (!ctx.cancelled()) {
        sched::Rect r;
        {
          std::lock_guard lock(mu);
          if (queue.empty()) return;
          r = queue.front();
          queue.pop_front();
        }
        ctx.run_task(w, r);
      }
    });
  }
};

}  // namespace

sched::PolicyInfo detail::fifo_info() {
  return {"fifo",
          "one shared queue of tiles in row-major order, one lock; an idle worker takes the next",
          {},
          "one tile; never splits",
          "no: which worker gets a tile depends on timing (the order tiles start in is fixed)",
          "one std::mutex held only to pop the queue, never while rendering",
          "the thesis (PARZSweep), parallel ZSweep",
          [](const sched::ParamValues&) { return std::make_unique<FifoPolicy>(); },
          {}};
}

}  // namespace parz::policies
