// libFuzzer target: the cost image's .npy reader (apps/cost_image.cpp) on any bytes. The input
// lives in a memfd, so the reader runs its real file code paths without the disk.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "cost_image.hpp"
#include "parz/base/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const int fd = ::memfd_create("npy", 0);
  if (fd < 0) return 0;
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) return 0;
  try {
    const auto c = parz::app::read_npy("/proc/self/fd/" + std::to_string(fd));
    // what it read is a whole image: the writer's bytes read back to the same pixels
    if (c.seconds.size() != static_cast<std::size_t>(c.width) * static_cast<std::size_t>(c.height)) __builtin_trap();
  } catch (const parz::InputError&) {}
  return 0;
}
