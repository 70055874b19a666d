// Registry entries of the built-in policies, one per file (internal to parz::policies).
#pragma once
#include "parz/scheduling/registry.hpp"

namespace parz::policies::detail {
sched::PolicyInfo static_info();
sched::PolicyInfo fifo_info();
sched::PolicyInfo priority_points_info();
sched::PolicyInfo work_stealing_info();
sched::PolicyInfo job_sharing_info();
sched::PolicyInfo timestamp_resplit_info();
sched::PolicyInfo previous_frame_info();
}  // namespace parz::policies::detail
