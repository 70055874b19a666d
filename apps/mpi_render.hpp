// `mpirun -np R parzsweep render SCENE --distribute STRATEGY ...`: one frame on R MPI ranks x
// T threads (docs/distributed.md). Built only when CMake finds MPI.
#pragma once
#include <string>
#include <vector>

#include "render_job.hpp"

namespace parz::app {

struct MpiRenderArgs {
  std::string scene;
  std::vector<std::string> sets;
  RenderOptions opts;
  std::string distribute;  ///< rank strategy spec, validated before MPI starts
  std::string out, report;
  bool png_alpha = false;
  int fail_rank = -1;  ///< testing: this rank throws after its first tiles (or, given none, when its work ends)
  bool measure_broadcast = false;  ///< also time an MPI_Bcast of the volume's samples from rank 0
};

/// Initialises MPI, renders, finalises; returns the process's exit code (the same on every
/// rank for set-up errors; a failure during the frame aborts every rank with its message).
int cmd_render_mpi(const MpiRenderArgs& args, int argc, char** argv);

}  // namespace parz::app
