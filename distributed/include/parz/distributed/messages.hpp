// The messages of one frame on several ranks (docs/distributed.md): their layout, which the
// MPI engine (apps/mpi_render.cpp) packs and unpacks, and their sizes, which the rank-level
// simulator (analysis/rank_sim.hpp) charges under its latency model. One definition, so that
// the two cannot drift apart.
#pragma once
#include <cstddef>
#include <cstdint>

namespace parz::dist {

/// A rank's results message, in doubles: a header, then one record per task, one index per
/// tile, one record per event (then the tiles' RGBA floats).
inline constexpr std::size_t kResultHeaderFields = 12, kTaskFields = 17, kEventFields = 8;

/// Bytes of a request for work (a rank's id).
constexpr std::uint64_t request_bytes() { return sizeof(int); }
/// Bytes of a batch of `tiles` tile indices.
constexpr std::uint64_t batch_bytes(std::size_t tiles) { return tiles * sizeof(int); }
/// Bytes of a rank's results: the doubles above, then `pixels` RGBA floats.
constexpr std::uint64_t result_bytes(std::size_t tasks, std::size_t tiles, std::uint64_t pixels, std::size_t events) {
  return (kResultHeaderFields + kTaskFields * tasks + tiles + kEventFields * events) * sizeof(double) +
         pixels * 4 * sizeof(float);
}

}  // namespace parz::dist
