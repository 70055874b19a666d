// libFuzzer target: the metaimage reader (read_metaimage) on one .mha file per input.
#include <cstddef>
#include <cstdint>

#include "fuzz_file.hpp"
#include "parz/sweep/error.hpp"
#include "parz/sweep/volume_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  parz::sweep::LoadOptions options;
  options.max_bytes = std::uint64_t{64} << 20;  // inputs declare any size: keep memory bounded
  try {
    parz::sweep::read_metaimage(parz::fuzz::input_file(data, size, ".mha"), options);
  } catch (const parz::sweep::InputError&) {
  }
  return 0;
}
