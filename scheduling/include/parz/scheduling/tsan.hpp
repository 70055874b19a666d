// ThreadSanitizer support for oneTBB's task hand-off. Debian's libtbb is not built with
// -fsanitize=thread, so TSan cannot see that task_group::run publishes a closure to the
// thread that runs it, nor that wait() sees the task's writes.
//
// Code that spawns TBB tasks calls release() before run() and wraps the body in Handoff:
// the wrapper acquires first, then copies the closure out of TBB's task object without
// instrumentation (TBB wrote that copy inside run(), after our release point, so no
// annotation can cover it), runs the copy fully instrumented, and releases. After wait(),
// call acquire(). One process-wide sync address: a task body cannot read a per-task
// address before it has acquired. Everything compiles to plain calls without TSan.
#pragma once
#include <utility>
#if defined(__SANITIZE_THREAD__)
#include <sanitizer/tsan_interface.h>
#define PARZ_NO_TSAN __attribute__((no_sanitize_thread))
#else
#define PARZ_NO_TSAN
#endif

namespace parz::sched::tsan {

inline char task_sync;

inline void release() {
#if defined(__SANITIZE_THREAD__)
  __tsan_release(&task_sync);
#endif
}
inline void acquire() {
#if defined(__SANITIZE_THREAD__)
  __tsan_acquire(&task_sync);
#endif
}

/// A task body for tbb::task_group::run (see the file comment).
template <class F>
class Handoff {
 public:
  explicit Handoff(F f) : f_(std::move(f)) {}
  PARZ_NO_TSAN void operator()() const {
    acquire();
    F local(f_);
    local();
    release();
  }

 private:
  F f_;
};

}  // namespace parz::sched::tsan
