// ThreadSanitizer annotations for oneTBB's task hand-off. Debian's libtbb is not built with
// -fsanitize=thread, so TSan cannot see that task_group::run publishes a closure to the
// thread that runs it, nor that wait() sees the task's writes. Code that spawns TBB tasks
// calls release() before run() and after a task body, and acquire() as a task body's first
// statement and after wait(). One process-wide sync address: a task body cannot read a
// per-task address before it has acquired. Compiles to nothing without -fsanitize=thread.
#pragma once
#if defined(__SANITIZE_THREAD__)
#include <sanitizer/tsan_interface.h>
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

}  // namespace parz::sched::tsan
