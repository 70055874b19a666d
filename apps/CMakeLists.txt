add_subdirectory(adapter)
# The parzsweep command-line program: thin; parses, calls the libraries, reports errors. The
# commands themselves (render jobs, profile, simulate, report, demo, sweep) are a static
# library that the Python module (python/) links too, so both give the same results.
add_library(parz_app STATIC render_job.cpp cmd_profile.cpp cmd_simulate.cpp cmd_report.cpp cmd_demo.cpp
            cmd_sweep.cpp sweep.cpp)
target_include_directories(parz_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(parz_app PUBLIC parz::sweep parz::policies parz::analysis parz::kernel_adapter
                      PRIVATE parz::warnings)
add_executable(parzsweep main.cpp)
target_link_libraries(parzsweep PRIVATE parz_app parz::warnings CLI11::CLI11)
install(TARGETS parzsweep RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
