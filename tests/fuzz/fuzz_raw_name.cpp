// libFuzzer target: the raw file-name pattern (name_XxYxZ_type.raw) and the path checks. The
// path names no file, so every input ends in a clean InputError after the name is parsed.
#include <cstddef>
#include <cstdint>
#include <string>

#include "parz/base/error.hpp"
#include "parz/sweep/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string name(reinterpret_cast<const char*>(data), size);
  for (char& c : name)
    if (c == '/' || c == '\0') c = '_';  // one file name in a directory that does not exist
  parz::sweep::LoadOptions options;
  options.max_bytes = std::uint64_t{64} << 20;
  try {
    parz::sweep::read_raw("/nonexistent-parz-fuzz/" + name, {}, options);
  } catch (const parz::InputError&) {}
  return 0;
}
