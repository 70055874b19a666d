# Benchmarks (PARZ_BUILD_BENCH): each a main with --policy/--threads/--rounds printing JSON lines.
add_executable(bench_scheduling scheduling.cpp)
target_link_libraries(bench_scheduling PRIVATE parz::policies parz::analysis parz_synthetic parz::warnings
                      CLI11::CLI11 nlohmann_json::nlohmann_json)
