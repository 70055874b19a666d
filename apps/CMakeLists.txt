add_subdirectory(adapter)
# The parzsweep command-line program: thin; parses, calls the libraries, reports errors. The
# commands themselves (render jobs, profile, simulate, report, demo, sweep) are a static
# library that the Python module (python/) links too, so both give the same results.
add_library(parz_app STATIC render_job.cpp cmd_profile.cpp cmd_simulate.cpp cmd_report.cpp cmd_demo.cpp
            cmd_sweep.cpp sweep.cpp cost_image.cpp)
target_include_directories(parz_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(parz_app PUBLIC parz::sweep parz::policies parz::analysis parz::kernel_adapter
                      PRIVATE parz::warnings)
add_executable(parzsweep main.cpp)
target_link_libraries(parzsweep PRIVATE parz_app parz::distributed parz::warnings CLI11::CLI11)
target_compile_definitions(parzsweep PRIVATE PARZ_VERSION="${PROJECT_VERSION}")
# render --distribute (docs/distributed.md): only the executable links MPI, so the libraries
# and the Python module do not need it. Without MPI the option says how to get it.
set(MPI_CXX_SKIP_MPICXX ON)  # the C API only: no deprecated C++ bindings
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  target_sources(parzsweep PRIVATE mpi_render.cpp)
  target_link_libraries(parzsweep PRIVATE MPI::MPI_CXX)
  target_compile_definitions(parzsweep PRIVATE PARZ_WITH_MPI)
  message(STATUS "parzsweep: MPI found (MPI ${MPI_CXX_VERSION}); render --distribute enabled")
else()
  message(STATUS "parzsweep: MPI not found; render --distribute disabled (install libopenmpi-dev)")
endif()
install(TARGETS parzsweep RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
include(${PROJECT_SOURCE_DIR}/cmake/ManPages.cmake)
