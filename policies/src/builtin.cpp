#include "parz/policies/builtin.hpp"

#include "infos.hpp"

namespace parz::policies {

void register_builtin(sched::Registry& registry) {
  registry.add(detail::static_info());
  registry.add(detail::fifo_info());
  registry.add(detail::priority_points_info());
  registry.add(detail::work_stealing_info());
  registry.add(detail::job_sharing_info());
  registry.add(detail::timestamp_resplit_info());
  registry.add(detail::previous_frame_info());
  if (registry.default_policy.empty()) registry.default_policy = "work-stealing";
}

const sched::Registry& builtin_registry() {
  static const sched::Registry registry = [] {
    sched::Registry r;
    register_builtin(r);
    return r;
  }();
  return registry;
}

}  // namespace parz::policies
