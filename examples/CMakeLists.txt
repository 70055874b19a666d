# A separate project that uses the installed parzsweep package with its own tile renderer:
# it needs only parz::base, parz::scheduling, parz::policies and parz::analysis (oneTBB,
# nlohmann_json), never the kernel.
#   cmake --install build/default --prefix /tmp/parz
#   cmake -S examples -B /tmp/parz-example -DCMAKE_PREFIX_PATH=/tmp/parz && cmake --build /tmp/parz-example
cmake_minimum_required(VERSION 3.25)
project(parzsweep_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(parzsweep 0.1 CONFIG REQUIRED)
add_executable(mandelbrot_tiles mandelbrot_tiles.cpp)
if(NOT parzsweep_analysis_FOUND)
  message(FATAL_ERROR "parz::analysis needs nlohmann_json (Debian: nlohmann-json3-dev)")
endif()
target_link_libraries(mandelbrot_tiles PRIVATE parz::scheduling parz::policies parz::analysis)
add_executable(foreign_model foreign_model.cpp)
target_link_libraries(foreign_model PRIVATE parz::scheduling parz::policies parz::analysis)
# docs/extending.md's programs: a renderer of one's own, a policy of one's own
foreach(x my_renderer my_policy)
  add_executable(${x} extending/${x}.cpp)
  target_link_libraries(${x} PRIVATE parz::scheduling parz::policies parz::analysis)
endforeach()
