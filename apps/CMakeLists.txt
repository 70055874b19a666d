add_subdirectory(adapter)
# The parzsweep command-line program: thin; parses, calls the libraries, reports errors.
add_executable(parzsweep main.cpp)
target_link_libraries(parzsweep PRIVATE parz::sweep parz::warnings CLI11::CLI11)
install(TARGETS parzsweep RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
