# parz::sweep — the RZSweep kernel: volumes and their readers, generators, images.
# Depends on nothing else of ours. Built with -ffp-contract=off and without fast-math:
# images must be bit-identical whatever tile or thread renders a pixel (design §3.7).
add_library(parz_sweep
  src/volume.cpp
  src/volume_io.cpp
  src/generators.cpp
  src/image.cpp
  src/transfer_function.cpp
  src/integrate.cpp
  src/camera.cpp
  src/scene.cpp
  src/kernel.cpp)
add_library(parz::sweep ALIAS parz_sweep)
set_target_properties(parz_sweep PROPERTIES EXPORT_NAME sweep OUTPUT_NAME parz_sweep)
target_include_directories(parz_sweep PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_options(parz_sweep PRIVATE -ffp-contract=off -fno-fast-math)
target_link_libraries(parz_sweep
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE parz::warnings PkgConfig::OIIO PkgConfig::CERF ZLIB::ZLIB)
install(TARGETS parz_sweep EXPORT ${PARZ_EXPORT_SWEEP}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
