// libFuzzer target: the metaimage reader (read_metaimage) on one .mha file per input.
#include "fuzz_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return parz::fuzz::read_volume_file(data, size, ".mha", [](const std::string& p, const parz::sweep::LoadOptions& o) {
    parz::sweep::read_metaimage(p, o);
  });
}
