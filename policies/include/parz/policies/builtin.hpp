// The built-in scheduling policies (one file each in policies/src) and the registry that
// holds them. Uses only parz::scheduling: no renderer knowledge.
#pragma once
#include "parz/scheduling/registry.hpp"

namespace parz::policies {

/// Add static, fifo, priority-points, work-stealing, job-sharing and timestamp-resplit.
void register_builtin(sched::Registry& registry);

/// A registry holding the built-in policies (built once, then read-only; thread-safe).
const sched::Registry& builtin_registry();

}  // namespace parz::policies
