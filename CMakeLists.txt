# parzsweep: tiled RZSweep volume rendering with pluggable tile-scheduling policies.
# One library target per module (parz::sweep, parz::scheduling, parz::policies, parz::analysis),
# an INTERFACE target for warnings, options for tests/bench/sanitizers, and an installed
# CMake package so that find_package(parzsweep CONFIG) works from another project.
cmake_minimum_required(VERSION 3.25)
project(parzsweep VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Tiled RZSweep volume rendering with pluggable scheduling policies")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(PARZ_BUILD_TESTS "Build the Catch2 test suite" ON)
option(PARZ_BUILD_BENCH "Build the benchmarks in bench/" OFF)
option(PARZ_WERROR "Treat warnings as errors (on under CI)" OFF)
set(PARZ_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address;undefined' or 'thread'")
# The instruction set the kernel module (parz::sweep) is built for. x86-64-v2 (SSE4.1 and up,
# every x86-64 CPU since 2009) rounds pixel footprints with one floor/ceil instruction instead
# of a dozen: about 14% of a frame. "avx2" (x86-64-v2 with AVX and AVX2, since 2013) doubles
# the width of the segment integral's vectorised quadrature: 1.04-1.08x on a ray-traversal
# frame and 1.01-1.04x on a sweep frame (docs/results.md). None of them changes a pixel: the
# module has no floating-point contraction (so no FMA) and no fast-math, and CI compares the
# images of a build at the baseline against the default's bit for bit. "auto" (the default)
# takes the highest of these the building machine's /proc/cpuinfo lists; "x86-64" builds for
# any x86-64 CPU. (auto does not pick x86-64-v3: some virtual machines hide LZCNT, which v3
# assumes and which an older CPU runs as BSR, silently; name it to get it.)
set(PARZ_KERNEL_ISA "auto" CACHE STRING "Instruction set of the kernel module: auto, x86-64, x86-64-v2, avx2 or x86-64-v3")
set_property(CACHE PARZ_KERNEL_ISA PROPERTY STRINGS auto x86-64 x86-64-v2 avx2 x86-64-v3)
if(DEFINED PARZ_X86_64_V2)  # the option before PARZ_KERNEL_ISA
  message(DEPRECATION "PARZ_X86_64_V2 is replaced by PARZ_KERNEL_ISA (auto, x86-64, x86-64-v2, avx2, x86-64-v3)")
  if(NOT PARZ_X86_64_V2 AND PARZ_KERNEL_ISA STREQUAL "auto")
    set(PARZ_KERNEL_ISA "x86-64")
  endif()
endif()
set(_parz_isa ${PARZ_KERNEL_ISA})
if(_parz_isa STREQUAL "auto")
  set(_parz_isa "x86-64")
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$" AND EXISTS /proc/cpuinfo)
    file(STRINGS /proc/cpuinfo _parz_flags REGEX "^flags" LIMIT_COUNT 1)
    set(_parz_v2 TRUE)
    foreach(f cx16 lahf_lm popcnt sse4_1 sse4_2 ssse3)
      if(NOT _parz_flags MATCHES " ${f}( |$)")
        set(_parz_v2 FALSE)
      endif()
    endforeach()
    if(_parz_v2)
      set(_parz_isa "x86-64-v2")
      if(_parz_flags MATCHES " avx( |$)" AND _parz_flags MATCHES " avx2( |$)" AND _parz_flags MATCHES " xsave( |$)")
        set(_parz_isa "avx2")
      endif()
    endif()
  endif()
endif()
# the flags parz::sweep gets (sweep/CMakeLists.txt)
if(_parz_isa STREQUAL "x86-64")
  set(PARZ_KERNEL_ARCH "")
elseif(_parz_isa STREQUAL "x86-64-v2" OR _parz_isa STREQUAL "x86-64-v3")
  set(PARZ_KERNEL_ARCH -march=${_parz_isa})
elseif(_parz_isa STREQUAL "avx2")
  set(PARZ_KERNEL_ARCH -march=x86-64-v2 -mavx2)
else()
  message(FATAL_ERROR "PARZ_KERNEL_ISA must be auto, x86-64, x86-64-v2, avx2 or x86-64-v3, not '${PARZ_KERNEL_ISA}'")
endif()
message(STATUS "parzsweep: the kernel module is built for ${_parz_isa} (PARZ_KERNEL_ISA=${PARZ_KERNEL_ISA})")

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(TBB CONFIG REQUIRED)
# Debian 12's OpenImageIOConfig.cmake references tools and OpenCV headers that the -dev
# package does not pull in; its pkg-config file is complete, so use that.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET GLOBAL OpenImageIO)
pkg_check_modules(CERF REQUIRED IMPORTED_TARGET GLOBAL libcerf)
find_package(ZLIB REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

# --- warnings: an INTERFACE target every project target links ---------------------------
add_library(parz_warnings INTERFACE)
add_library(parz::warnings ALIAS parz_warnings)
set_target_properties(parz_warnings PROPERTIES EXPORT_NAME warnings)
target_compile_options(parz_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${PARZ_WERROR}>:-Werror>)
# GCC 12 at -O3 reports -Wrestrict inside libstdc++'s std::string operator+ (GCC PR 105329,
# a false positive fixed in GCC 13); it fires on ordinary string concatenation.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(parz_warnings INTERFACE -Wno-restrict)
endif()

# --- sanitizers: applied globally so every target and test agrees ------------------------
if(PARZ_SANITIZE)
  set(_san "")
  foreach(s IN LISTS PARZ_SANITIZE)
    if(NOT s MATCHES "^(address|undefined|thread)$")
      message(FATAL_ERROR "PARZ_SANITIZE: unknown sanitizer '${s}' (valid: address, undefined, thread)")
    endif()
    list(APPEND _san ${s})
  endforeach()
  if("thread" IN_LIST _san AND ("address" IN_LIST _san))
    message(FATAL_ERROR "PARZ_SANITIZE: 'thread' cannot be combined with 'address'")
  endif()
  list(JOIN _san "," _san_flags)
  # -O1: the sanitizers' own advice; keeps the suite fast with usable frames (-g from Debug)
  add_compile_options(-fsanitize=${_san_flags} -fno-omit-frame-pointer -fno-sanitize-recover=all -O1)
  # GCC 12 reports -Wmaybe-uninitialized inside libstdc++ (<regex>, std::function) once
  # sanitizer instrumentation changes inlining; the plain build keeps the warning.
  add_compile_options(-Wno-maybe-uninitialized)
  add_link_options(-fsanitize=${_san_flags})
endif()

# --- libFuzzer targets (tests/fuzz): clang only; every target instrumented for coverage ----
option(PARZ_BUILD_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(PARZ_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PARZ_BUILD_FUZZ needs clang (cmake --preset fuzz uses clang++-14)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(cmake/ParzModule.cmake)
set(PARZ_EXPORT_SCHEDULING parzsweep-scheduling-targets)
set(PARZ_EXPORT_SWEEP parzsweep-sweep-targets)
set(PARZ_EXPORT_ANALYSIS parzsweep-analysis-targets)

add_subdirectory(base)
add_subdirectory(scheduling)
add_subdirectory(policies)
add_subdirectory(distributed)
add_subdirectory(sweep)
add_subdirectory(analysis)
add_subdirectory(apps)
option(PARZ_BUILD_PYTHON "Build the Python module when pybind11 is found" ON)
if(PARZ_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(PARZ_BUILD_TESTS OR PARZ_BUILD_BENCH)
  add_subdirectory(tests/support)  # synthetic renderers shared by tests and benchmarks
  # the renderers outside the kernel (examples/), built in-tree too: the cost model and the
  # simulator held to them (docs/simulator.md "Renderers the model was not fitted on")
  add_executable(foreign_model examples/foreign_model.cpp)
  target_link_libraries(foreign_model PRIVATE parz::analysis parz::policies parz::warnings nlohmann_json::nlohmann_json)
  # docs/extending.md's two programs, compiled and run as tests (tests/CMakeLists.txt)
  foreach(x my_renderer my_policy)
    add_executable(extending_${x} examples/extending/${x}.cpp)
    target_link_libraries(extending_${x} PRIVATE parz::analysis parz::policies parz::warnings)
  endforeach()
endif()

if(PARZ_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(PARZ_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(PARZ_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# --- install: headers, libraries, package config + version -------------------------------
install(TARGETS parz_warnings EXPORT ${PARZ_EXPORT_SCHEDULING})
install(EXPORT ${PARZ_EXPORT_SCHEDULING} NAMESPACE parz::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/parzsweep)
install(EXPORT ${PARZ_EXPORT_SWEEP} NAMESPACE parz::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/parzsweep)
install(EXPORT ${PARZ_EXPORT_ANALYSIS} NAMESPACE parz::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/parzsweep)
configure_package_config_file(cmake/parzsweepConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/parzsweepConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/parzsweep)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/parzsweepConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/parzsweepConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/parzsweepConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/parzsweep)

# --- a Debian package: cpack -G DEB (in the build tree) -> parzsweep_VERSION_ARCH.deb ------
# Everything `cmake --install` puts in place, under /usr: the CLI and its man pages, the
# libraries, headers and CMake package, the image plugin (LIBDIR/parzsweep) and the Python
# module (lib/python3/dist-packages). Run-time dependencies from dpkg-shlibdeps; the -dev
# packages a find_package user compiles against are recommended.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME parzsweep)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_CONTACT "parzsweep developers <parzsweep-dev@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_STRIP_FILES ON)  # the binaries without their debug sections (the build tree keeps them)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3-numpy")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "libtbb-dev, nlohmann-json3-dev, libcerf-dev, libpugixml-dev, libnifti2-dev, zlib1g-dev")
include(CPack)
