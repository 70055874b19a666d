// libFuzzer target: the NRRD reader on an attached-data file (header and data in one input).
// The input lives in a memfd, so the reader runs its real file code paths without the disk.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "parz/base/error.hpp"
#include "parz/sweep/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const int fd = ::memfd_create("nrrd", 0);
  if (fd < 0) return 0;
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) return 0;
  parz::sweep::LoadOptions options;
  options.max_bytes = std::uint64_t{64} << 20;  // a fuzzer's inputs declare any size: keep memory bounded
  options.non_finite = size % 2 ? parz::sweep::NonFinitePolicy::transparent : parz::sweep::NonFinitePolicy::reject;
  try {
    parz::sweep::read_nrrd("/proc/self/fd/" + std::to_string(fd), options);
  } catch (const parz::InputError&) {}
  return 0;
}
