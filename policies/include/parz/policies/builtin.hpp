// The built-in scheduling policies (one file each in policies/src) and the registry that
// holds them. Uses only parz::scheduling: no renderer knowledge.
#pragma once
#include "parz/scheduling/registry.hpp"

namespace parz::policies {

/// Add every built-in policy (one file each in policies/src; `parzsweep policies` lists them).
void register_builtin(sched::Registry& registry);

/// A registry holding the built-in policies (built once, then read-only; thread-safe).
const sched::Registry& builtin_registry();

}  // namespace parz::policies
