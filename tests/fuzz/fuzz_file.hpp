// For the file-format targets: the input written to a file on tmpfs (/dev/shm) under the
// extension its reader expects (libnifti picks its code path by the name), rewritten per input.
#pragma once
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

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

}  // namespace parz::fuzz
