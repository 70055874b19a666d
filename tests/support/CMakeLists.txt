# Synthetic tile renderers, shared by the tests and the benchmarks (not installed).
add_library(parz_synthetic STATIC synthetic.cpp)
target_include_directories(parz_synthetic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(parz_synthetic PUBLIC parz::scheduling PRIVATE parz::warnings)
