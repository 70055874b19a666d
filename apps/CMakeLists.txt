add_subdirectory(adapter)
# The parzsweep command-line program: thin; parses, calls the libraries, reports errors.
add_executable(parzsweep main.cpp render_job.cpp cmd_profile.cpp cmd_simulate.cpp cmd_report.cpp cmd_demo.cpp cmd_sweep.cpp sweep.cpp)
target_link_libraries(parzsweep PRIVATE parz::sweep parz::policies parz::analysis parz::kernel_adapter
                      parz::warnings CLI11::CLI11)
install(TARGETS parzsweep RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
