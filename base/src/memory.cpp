#include "parz/base/memory.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <limits>
#include <string>

#include "parz/base/error.hpp"

namespace parz {

namespace {
std::atomic<const char*> g_current{nullptr};

std::uint64_t meminfo_available() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  std::uint64_t kb = 0;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024;
  return std::numeric_limits<std::uint64_t>::max();
}

std::uint64_t address_space_used() {
  std::ifstream in("/proc/self/statm");
  std::uint64_t pages = 0;
  if (!(in >> pages)) return 0;
  return pages * static_cast<std::uint64_t>(::sysconf(_SC_PAGESIZE));
}
}  // namespace

std::uint64_t available_memory() {
  std::uint64_t avail = meminfo_available();
  rlimit rl{};
  if (::getrlimit(RLIMIT_AS, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
    const std::uint64_t used = address_space_used();
    const std::uint64_t left = rl.rlim_cur > used ? rl.rlim_cur - used : 0;
    avail = std::min(avail, left);
  }
  return avail;
}

std::string format_bytes(std::uint64_t bytes) {
  char buf[48];
  const double b = static_cast<double>(bytes);
  if (b >= 1024.0 * 1024 * 1024) std::snprintf(buf, sizeof buf, "%.2f GiB", b / (1024.0 * 1024 * 1024));
  else if (b >= 1024.0 * 1024) std::snprintf(buf, sizeof buf, "%.1f MiB", b / (1024.0 * 1024));
  else std::snprintf(buf, sizeof buf, "%llu bytes", static_cast<unsigned long long>(bytes));
  return buf;
}

void require_memory(std::uint64_t bytes, const std::string& what, const std::string& purpose) {
  const std::uint64_t avail = available_memory();
  if (bytes > avail)
    throw InputError(what + ": needs " + format_bytes(bytes) + " for " + purpose + ", more than the " +
                     format_bytes(avail) + " this process can allocate (ulimit -v and the system's available memory)");
}

const char* current_allocation() { return g_current.load(); }
AllocationScope::AllocationScope(const char* what) : previous_(g_current.exchange(what)) {}
AllocationScope::~AllocationScope() { g_current.store(previous_); }

}  // namespace parz
