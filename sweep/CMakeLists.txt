# parz::sweep — the RZSweep kernel: volumes and their readers, generators, images, scenes,
# camera, transfer function, segment integral, sweep, oracle and reference. Depends on
# nothing else of ours. Built with -ffp-contract=off and without fast-math: images must be
# bit-identical whatever tile or thread renders a pixel (design §3.7).
set(_sweep_arch "")
if(PARZ_X86_64_V2)
  set(_sweep_arch -march=x86-64-v2)
endif()
parz_add_module(sweep
  SOURCES src/json_input.cpp src/memory.cpp src/output.cpp src/volume.cpp src/volume_io.cpp src/generators.cpp src/image.cpp
          src/transfer_function.cpp src/integrate.cpp src/camera.cpp src/scene.cpp src/kernel.cpp
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::OIIO PkgConfig::CERF ZLIB::ZLIB
  COMPILE_OPTIONS -ffp-contract=off -fno-fast-math ${_sweep_arch}
  EXPORT ${PARZ_EXPORT_SWEEP})
