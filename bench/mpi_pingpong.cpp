// MPI ping-pong between ranks 0 and 1: the one-way time of a message of each size, as JSON
// lines, and the fit of the rank simulator's latency model (per message + per byte) to them.
//   mpirun -np 2 build/release-bench/bench/bench_mpi_pingpong [--rounds N]
// (as root: --allow-run-as-root). docs/distributed.md gives the numbers for this machine.
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  int rounds = 200;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--rounds") == 0) rounds = std::max(1, std::atoi(argv[i + 1]));
  if (size != 2) {
    if (rank == 0) std::fprintf(stderr, "bench_mpi_pingpong: run it on exactly 2 ranks (mpirun -np 2)\n");
    MPI_Finalize();
    return 2;
  }
  std::vector<char> buf(1 << 23);
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (std::size_t bytes = 4; bytes <= buf.size(); bytes *= 4) {
    const int reps = bytes > (1 << 20) ? std::max(5, rounds / 20) : rounds;
    double best = 1e30;
    for (int r = 0; r < reps; ++r) {
      MPI_Barrier(MPI_COMM_WORLD);
      const double t0 = MPI_Wtime();
      if (rank == 0) {
        MPI_Send(buf.data(), static_cast<int>(bytes), MPI_BYTE, 1, 0, MPI_COMM_WORLD);
        MPI_Recv(buf.data(), static_cast<int>(bytes), MPI_BYTE, 1, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      } else {
        MPI_Recv(buf.data(), static_cast<int>(bytes), MPI_BYTE, 0, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        MPI_Send(buf.data(), static_cast<int>(bytes), MPI_BYTE, 0, 0, MPI_COMM_WORLD);
      }
      best = std::min(best, (MPI_Wtime() - t0) / 2);  // one way: half the round trip
    }
    if (rank == 0) {
      std::printf("{\"bench\":\"mpi_pingpong\",\"bytes\":%zu,\"one_way_s\":%.9g,\"reps\":%d}\n", bytes, best, reps);
      sx += static_cast<double>(bytes);
      sy += best;
      sxx += static_cast<double>(bytes) * static_cast<double>(bytes);
      sxy += static_cast<double>(bytes) * best;
      ++n;
    }
  }
  if (rank == 0) {  // least squares: one_way = a + b * bytes
    const double b = (n * sxy - sx * sy) / (n * sxx - sx * sx), a = (sy - b * sx) / n;
    std::printf(
        "{\"bench\":\"mpi_pingpong\",\"fit\":\"one_way = per_message + bytes * per_byte\",\"per_message_s\":%.6g,"
        "\"per_byte_s\":%.6g,\"latency_us\":%.3g,\"gbytes_per_s\":%.3g}\n",
        a, b, 1e6 * a, b > 0 ? 1e-9 / b : 0.0);
  }
  MPI_Finalize();
  return 0;
}
