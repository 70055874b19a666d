# Benchmarks (PARZ_BUILD_BENCH): each a main with --policy/--threads/--rounds printing JSON lines.
add_executable(bench_scheduling scheduling.cpp)
target_link_libraries(bench_scheduling PRIVATE parz::policies parz::analysis parz_synthetic parz::warnings
                      CLI11::CLI11 nlohmann_json::nlohmann_json)

get_filename_component(PARZ_SCENES_DIR_DEFAULT "${PROJECT_SOURCE_DIR}/../shared/scenes" ABSOLUTE)
add_executable(bench_kernel kernel.cpp)
target_include_directories(bench_kernel PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(bench_kernel PRIVATE PARZ_DEFAULT_SCENES_DIR="${PARZ_SCENES_DIR_DEFAULT}")
target_link_libraries(bench_kernel PRIVATE parz::sweep parz::warnings CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(bench_simulator simulator.cpp)
target_link_libraries(bench_simulator PRIVATE parz::analysis parz::policies parz::warnings CLI11::CLI11
                      nlohmann_json::nlohmann_json)

# MPI ping-pong (docs/distributed.md): the rank simulator's latency model measured, when MPI is found
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  add_executable(bench_mpi_pingpong mpi_pingpong.cpp)
  target_link_libraries(bench_mpi_pingpong PRIVATE MPI::MPI_CXX parz::warnings)
endif()

