#include "parz/scheduling/threads.hpp"

#include <sys/resource.h>

#include <map>
#include <cstring>
#include <fstream>
#include <latch>
#include <memory>
#include <mutex>
#include <vector>

namespace parz::sched {
namespace {

std::string limit_text(int resource, std::size_t unit, const char* suffix) {
  rlimit r{};
  if (::getrlimit(resource, &r) != 0) return "?";
  if (r.rlim_cur == RLIM_INFINITY) return "unlimited";
  return std::to_string(r.rlim_cur / unit) + suffix;
}

void* trampoline(void* arg) {
  std::unique_ptr<std::function<void()>> body(static_cast<std::function<void()>*>(arg));
  (*body)();
  return nullptr;
}

}  // namespace

std::string thread_limits_text(std::size_t stack_bytes) {
  std::string max = "?";
  std::ifstream in("/proc/sys/kernel/threads-max");
  if (in) in >> max;
  return "ulimit -u " + limit_text(RLIMIT_NPROC, 1, "") + ", ulimit -v " + limit_text(RLIMIT_AS, 1024, " KiB") +
         " (each thread reserves a " + std::to_string((stack_bytes + (1 << 20) - 1) >> 20) +
         " MiB stack), kernel.threads-max " + max;
}

pthread_t start_thread(std::function<void()> body, std::size_t stack_bytes, const std::string& who, int index,
                       int count) {
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  if (stack_bytes) pthread_attr_setstacksize(&attr, stack_bytes);
  std::size_t stack = 0;
  pthread_attr_getstacksize(&attr, &stack);
  auto* arg = new std::function<void()>(std::move(body));
  pthread_t t{};
  const int rc = pthread_create(&t, &attr, trampoline, arg);
  pthread_attr_destroy(&attr);
  if (rc != 0) {
    delete arg;
    throw ThreadLimitError(who + ": cannot start " + std::to_string(count) + " threads: the system refused thread " +
                           std::to_string(index + 1) + " (" + std::strerror(rc) +
                           "); limits: " + thread_limits_text(stack) + ". Ask for fewer threads or raise the limit");
  }
  return t;
}

void require_threads(int count, std::size_t stack_bytes, const std::string& who) {
  static std::mutex mu;                       // one probe at a time, so that two do not count each other's threads
  static std::map<std::size_t, int> checked;  // stack size -> most threads seen running at once
  std::lock_guard lock(mu);
  if (count <= checked[stack_bytes]) return;
  std::latch all_started(1);
  std::vector<pthread_t> started;
  started.reserve(static_cast<std::size_t>(count));
  try {
    for (int i = 0; i < count; ++i)
      started.push_back(start_thread([&all_started] { all_started.wait(); }, stack_bytes, who, i, count));
  } catch (...) {
    all_started.count_down();
    for (pthread_t t : started) pthread_join(t, nullptr);
    throw;
  }
  all_started.count_down();
  for (pthread_t t : started) pthread_join(t, nullptr);
  checked[stack_bytes] = count;
}

}  // namespace parz::sched
