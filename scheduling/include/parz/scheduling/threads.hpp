// Starting many threads, and saying clearly when the system will not. A thread reserves its
// stack in virtual memory (ulimit -v) and counts against the process limit (ulimit -u,
// kernel.threads-max, a container's pids limit): past them pthread_create fails, and a
// thread pool that had already handed out part of a frame would wait forever for the rest.
// So the executor and the simulator reserve every thread a frame needs before it starts,
// and a refusal is a ThreadLimitError that names the count and the limits in force.
#pragma once
#include <cstddef>
#include <functional>
#include <pthread.h>
#include <stdexcept>
#include <string>

#include "parz/base/error.hpp"

namespace parz::sched {

/// The system refused a thread: the message names how many were asked for, which one failed,
/// why, and the limits in force. A request the system cannot meet: input (exit 1).
class ThreadLimitError : public InputError {
 public:
  using InputError::InputError;
};

/// "ulimit -u 63457, ulimit -v unlimited, kernel.threads-max 126914": the limits that bound
/// how many threads of `stack_bytes` this process may start.
std::string thread_limits_text(std::size_t stack_bytes);

/// Start a joinable thread running `body` with a stack of `stack_bytes` (0: the system's
/// default). Throws ThreadLimitError("`who`: cannot start thread I of N: ...").
pthread_t start_thread(std::function<void()> body, std::size_t stack_bytes, const std::string& who, int index,
                       int count);

/// Check that `count` more threads of `stack_bytes` can run at once (each started, all
/// alive together, then ended), so that a pool that starts them later does not fail midway.
/// Counts already checked in this process are not checked again. Throws ThreadLimitError.
void require_threads(int count, std::size_t stack_bytes, const std::string& who);

}  // namespace parz::sched
