// libFuzzer target: policy specs (NAME[:key=value,...]) through the built-in registry.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "parz/policies/builtin.hpp"
#include "parz/scheduling/registry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view spec(reinterpret_cast<const char*>(data), size);
  try {
    auto policy = parz::policies::builtin_registry().create(spec);
    (void)policy->params();
  } catch (const parz::sched::PolicyError&) {}
  return 0;
}
