// libFuzzer target: the vti reader (read_vti) on one .vti file per input.
#include "fuzz_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return parz::fuzz::read_volume_file(
      data, size, ".vti", [](const std::string& p, const parz::sweep::LoadOptions& o) { parz::sweep::read_vti(p, o); });
}
