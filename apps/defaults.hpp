// The one set of defaults of a render or simulate request, used by the CLI (its options and
// their --help), the Python module (its keyword defaults, and parzsweep.defaults) and sweep
// specs, so that the same call means the same run everywhere. tests/python checks that the
// CLI's help, the Python signatures and parzsweep.defaults agree.
#pragma once
#include <algorithm>
#include <thread>

namespace parz::app::defaults {

inline constexpr const char* kTiles = "8x8";  ///< render, simulate, sweep: a grid of 8 x 8 tiles
/// simulate: every power of two from 1 to 1024 workers
inline constexpr const char* kSimulateThreads = "1,2,4,8,16,32,64,128,256,512,1024";
inline constexpr const char* kSimulatePolicies = "all";
/// render: one worker per core the machine has (the policy: the registry's default_policy)
inline int render_threads() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

}  // namespace parz::app::defaults
