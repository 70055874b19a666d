# parz::sweep — the RZSweep kernel: volumes and their readers, generators, images, scenes,
# camera, transfer function, segment integral, sweep, oracle and reference. Depends on
# parz::base only. Built with -ffp-contract=off and without fast-math: images must be
# bit-identical whatever tile or thread renders a pixel (design §3.7).
set(_sweep_arch ${PARZ_KERNEL_ARCH})  # from the top level's PARZ_KERNEL_ISA
# Volume formats: pugixml for VTK's XML, Debian's libnifti2 (and its znz gzip layer) for
# NIfTI. NIfTI's own CMake config names tools the -dev package does not ship, so find the
# library and header directly.
pkg_check_modules(PUGIXML REQUIRED IMPORTED_TARGET GLOBAL pugixml)
find_library(PARZ_NIFTI2_LIB nifti2 REQUIRED)
find_library(PARZ_ZNZ_LIB znz REQUIRED)
find_path(PARZ_NIFTI_INCLUDE nifti2_io.h PATH_SUFFIXES nifti REQUIRED)
parz_add_module(sweep
  SOURCES src/io_util.cpp src/volume.cpp src/volume_io.cpp src/metaimage.cpp src/vti.cpp src/nifti.cpp src/nrrd_writer.cpp src/generators.cpp src/image.cpp
          src/transfer_function.cpp src/integrate.cpp src/camera.cpp src/scene.cpp src/volume_scene.cpp
          src/kernel/classification.cpp src/kernel/frame.cpp src/kernel/shaft.cpp src/kernel/sweep.cpp
          src/kernel/bands.cpp src/kernel/rays.cpp src/kernel/oracle.cpp src/kernel/reference.cpp
  PUBLIC parz::base
  PRIVATE PkgConfig::CERF ZLIB::ZLIB PkgConfig::PUGIXML ${PARZ_NIFTI2_LIB} ${PARZ_ZNZ_LIB} ${CMAKE_DL_LIBS}
  COMPILE_OPTIONS -ffp-contract=off -fno-fast-math ${_sweep_arch}
  EXPORT ${PARZ_EXPORT_SWEEP})
target_include_directories(parz_sweep PRIVATE ${PARZ_NIFTI_INCLUDE})
# The kernel at -O3 in the default RelWithDebInfo build too (its -O2 otherwise): at -O2 a
# sweep frame took 1.22-1.25x as long, one thread (docs/results.md), with the same pixels.
# Release is -O3 already; the sanitizer and Debug builds keep their own levels.
target_compile_options(parz_sweep PRIVATE $<$<CONFIG:RelWithDebInfo>:-O3>)

# OpenImageIO in a plugin that src/image.cpp loads with dlopen on the first image it encodes or
# reads: linked in, its ~260 shared libraries cost every process 0.4-0.5 s of start-up, also
# the commands that never touch an image. Built beside the binaries as an installed tree lays
# it out (LIBDIR/parzsweep/), and installed there; parz_sweep depends on it so that building
# any program builds the plugin too.
add_library(parz_image_oiio MODULE src/image_oiio.cpp)
target_link_libraries(parz_image_oiio PRIVATE PkgConfig::OIIO parz::warnings)
set_target_properties(parz_image_oiio PROPERTIES PREFIX "" OUTPUT_NAME parz_image_oiio CXX_VISIBILITY_PRESET hidden
                      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/parzsweep)
install(TARGETS parz_image_oiio LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/parzsweep)
add_dependencies(parz_sweep parz_image_oiio)
target_compile_definitions(parz_sweep PRIVATE
  PARZ_IMAGE_PLUGIN_NAME="parz_image_oiio.so"
  PARZ_IMAGE_PLUGIN_LIBDIR="${CMAKE_INSTALL_LIBDIR}"
  PARZ_IMAGE_PLUGIN_BUILD="$<TARGET_FILE:parz_image_oiio>"
  PARZ_IMAGE_PLUGIN_INSTALL="${CMAKE_INSTALL_FULL_LIBDIR}/parzsweep/parz_image_oiio.so")
