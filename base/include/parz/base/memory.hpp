// What a run may allocate, known before it allocates: a large image or volume is refused
// with its size and the key that asked for it, instead of failing later with a bare
// std::bad_alloc. The budget is the smaller of the address-space limit (ulimit -v) left
// to the process and the memory the system reports available (MemAvailable).
#pragma once
#include <cstdint>
#include <string>

namespace parz {

/// Bytes this process can still allocate (UINT64_MAX when nothing limits it).
std::uint64_t available_memory();
/// "3.81 GiB" and the like, for messages.
std::string format_bytes(std::uint64_t bytes);
/// InputError "`what`: needs N for `purpose`, more than the M available (...)" when
/// `bytes` exceeds available_memory().
void require_memory(std::uint64_t bytes, const std::string& what, const std::string& purpose);

/// The allocation in progress, named in the message of a std::bad_alloc that escapes anyway
/// (set for the scope of an AllocationScope; the program's entry point reads it).
const char* current_allocation();
class AllocationScope {
 public:
  explicit AllocationScope(const char* what);
  ~AllocationScope();
  AllocationScope(const AllocationScope&) = delete;
  AllocationScope& operator=(const AllocationScope&) = delete;

 private:
  const char* previous_;
};

}  // namespace parz
