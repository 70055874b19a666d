// For the file-format targets: the input written to a file on tmpfs (/dev/shm) under the
// extension its reader expects (libnifti picks its code path by the name), rewritten per
// input, and handed to the reader with a bounded memory limit.
#pragma once
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "parz/base/error.hpp"
#include "parz/sweep/volume_io.hpp"

namespace parz::fuzz {

inline std::string input_file(const std::uint8_t* data, std::size_t size, const char* ext) {
  static const std::string dir = ::access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
  const std::string path = dir + "/parz-fuzz-" + std::to_string(::getpid()) + ext;
  if (FILE* f = std::fopen(path.c_str(), "wb")) {
    if (size) std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  return path;
}

/// Run `reader(path, options)` on the input saved as a file with extension `ext`; a clean
/// InputError is the expected outcome for most inputs, anything else is a finding.
template <class Reader>
int read_volume_file(const std::uint8_t* data, std::size_t size, const char* ext, Reader reader) {
  sweep::LoadOptions options;
  options.max_bytes = std::uint64_t{64} << 20;  // inputs declare any size: keep memory bounded
  try {
    reader(input_file(data, size, ext), options);
  } catch (const parz::InputError&) {}
  return 0;
}

}  // namespace parz::fuzz
