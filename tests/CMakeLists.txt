# Catch2 v2 tests, registered in CTest one test case each (catch_discover_tests) and
# labelled with their Catch tags, so `ctest -L invariant` or `ctest -R volume` both work.
find_package(Catch2 2 REQUIRED)
include(Catch)

set(PARZ_DATA_DIR_DEFAULT "${PROJECT_SOURCE_DIR}/../shared/data")
get_filename_component(PARZ_DATA_DIR_DEFAULT "${PARZ_DATA_DIR_DEFAULT}" ABSOLUTE)

add_library(parz_test_support STATIC support/support.cpp support/trace_check.cpp test_main.cpp)
target_include_directories(parz_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(parz_test_support PUBLIC PARZ_DEFAULT_DATA_DIR="${PARZ_DATA_DIR_DEFAULT}")
target_link_libraries(parz_test_support PUBLIC Catch2::Catch2 ZLIB::ZLIB parz::scheduling parz_synthetic PRIVATE parz::warnings)
# The kernel's test set-up apart, so that the scheduling and analysis tests (all the thread
# sanitizer stage builds) do not pull in the sweep library.
add_library(parz_test_kernel STATIC support/kernel_setup.cpp)
target_link_libraries(parz_test_kernel PUBLIC parz_test_support parz::sweep PRIVATE parz::warnings)
# Build time (CI builds the tests three times): Catch2's main is 17k lines of someone else's
# code that no test steps through, so it is compiled unoptimised and without debug info, and
# left uninstrumented by ASan/UBSan (they mix with plain code; TSan keeps it instrumented,
# since its run-time must see every access). 93 s -> 11 s for this one file under ASan.
set(_main_opts -O0 -g0)
if(("address" IN_LIST PARZ_SANITIZE OR "undefined" IN_LIST PARZ_SANITIZE) AND NOT "thread" IN_LIST PARZ_SANITIZE)
  list(APPEND _main_opts -fno-sanitize=all)
endif()
set_source_files_properties(test_main.cpp PROPERTIES COMPILE_OPTIONS "${_main_opts}")

# Sanitizer run-time options travel with the tests, so plain `ctest` in a sanitizer build
# checks what CI checks. TSan: see tsan.supp for why two TBB frames are suppressed.
set(PARZ_TEST_ENV "")
if("thread" IN_LIST PARZ_SANITIZE)
  set(PARZ_TEST_ENV "TSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/tsan.supp:history_size=7:halt_on_error=1")
elseif("address" IN_LIST PARZ_SANITIZE OR "undefined" IN_LIST PARZ_SANITIZE)
  set(PARZ_TEST_ENV "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endif()
# The tests profile generated scenes of microsecond rects on a shared host, where the cost
# model's held-out error is the host's noise: `simulate` would refuse those profiles. They test
# the code, not the host, so they accept the model's error (PARZSWEEP_ACCEPT_MODEL_ERROR=1);
# the refusal itself is tested with the variable removed (test_cli.cpp "a profile whose model
# misses its goal"). The Catch executables set it in test_main.cpp: catch_discover_tests hands
# its PROPERTIES on as words, so a second ENVIRONMENT entry would become a property name.
set(PARZ_SCRIPT_TEST_ENV ${PARZ_TEST_ENV} "PARZSWEEP_ACCEPT_MODEL_ERROR=1")

# parz_add_tests(NAME src... LIBS libs...): one executable, its cases discovered and labelled.
function(parz_add_tests name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE parz_test_support parz::warnings ${ARG_LIBS})
  # Sanitizer builds compile the test files themselves at -O0 (43 s -> 15 s for test_cli.cpp
  # under ASan): the work they check runs in the libraries, which keep the sanitizers' -O1.
  if(PARZ_SANITIZE)
    target_compile_options(${name} PRIVATE -O0)
  endif()
  catch_discover_tests(${name} TEST_PREFIX "${name}."
    PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:" TIMEOUT 900 ENVIRONMENT "${PARZ_TEST_ENV}")
  # Label each discovered test with its Catch tags (runs at ctest time, after discovery).
  set(label_script "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
  file(GENERATE OUTPUT "${label_script}" CONTENT
"set(PARZ_LABEL_EXE \"$<TARGET_FILE:${name}>\")
set(PARZ_LABEL_PREFIX \"${name}.\")
include(\"${PROJECT_SOURCE_DIR}/cmake/CatchTagLabels.cmake\")
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${label_script}")
endfunction()

parz_add_tests(sweep_tests
  SOURCES test_volume_io.cpp test_generators.cpp test_image.cpp test_formats.cpp
  LIBS parz::sweep nlohmann_json::nlohmann_json)
target_compile_definitions(sweep_tests PRIVATE PARZ_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

parz_add_tests(scheduling_tests
  SOURCES test_base.cpp test_scheduling.cpp test_distributed.cpp
  LIBS parz::scheduling parz::policies parz::distributed)

parz_add_tests(kernel_tests
  SOURCES test_kernel.cpp test_integrate.cpp test_scene.cpp
  LIBS parz_test_kernel parz::sweep parz::scheduling parz::policies parz::kernel_adapter)
target_compile_definitions(kernel_tests PRIVATE PARZ_SANITIZED=$<BOOL:${PARZ_SANITIZE}>)

parz_add_tests(analysis_tests
  SOURCES test_analysis.cpp
  LIBS parz::analysis parz::policies parz::scheduling)

parz_add_tests(cli_tests
  SOURCES test_cli.cpp
  LIBS parz_test_kernel parz::sweep parz::policies nlohmann_json::nlohmann_json)
target_compile_definitions(cli_tests PRIVATE PARZ_CLI_PATH="$<TARGET_FILE:parzsweep>" PARZ_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(cli_tests parzsweep)

parz_add_tests(hostile_tests
  SOURCES test_hostile.cpp test_hostile_study.cpp
  LIBS parz::sweep parz::scheduling parz::policies parz::analysis nlohmann_json::nlohmann_json)
target_compile_definitions(hostile_tests PRIVATE PARZ_CLI_PATH="$<TARGET_FILE:parzsweep>" PARZ_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           PARZ_SANITIZED=$<BOOL:${PARZ_SANITIZE}>)
add_dependencies(hostile_tests parzsweep)

# docs/extending.md: its programs run (built from examples/extending/), and the code the page
# shows is theirs, byte for byte (tests/doc_snippets.sh)
add_test(NAME extending_my_renderer COMMAND extending_my_renderer)
set_tests_properties(extending_my_renderer PROPERTIES TIMEOUT 300 LABELS "docs"
                     PASS_REGULAR_EXPRESSION "fifo +real, +P = 2.*fifo +simulated, P = 64: makespan")
add_test(NAME extending_my_policy COMMAND extending_my_policy)
set_tests_properties(extending_my_policy PROPERTIES TIMEOUT 120 LABELS "docs"
                     PASS_REGULAR_EXPRESSION "every pixel once: yes.*simulated, P = 16: makespan")
add_test(NAME doc_snippets COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/doc_snippets.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(doc_snippets PROPERTIES TIMEOUT 60 LABELS "docs")

# the README's marked command blocks, run as written from a scratch checkout, their output as shown
if(PARZ_PYTHON_DIR)
  add_test(NAME readme_commands COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/readme_commands.py ${PROJECT_SOURCE_DIR}
           ${PROJECT_BINARY_DIR})
  set_tests_properties(readme_commands PROPERTIES TIMEOUT 900 LABELS "docs")
endif()

# docs/architecture.md's module graph: every module's includes within the modules it may use.
add_test(NAME module_graph COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/module_graph.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(module_graph PROPERTIES TIMEOUT 60 LABELS "unit;design")

# The HTML report in a real browser (headless Chromium) and its SVG/trace parsed as XML/JSON.
add_test(NAME report_browser COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/report_browser.sh $<TARGET_FILE:parzsweep>
         ${CMAKE_CURRENT_BINARY_DIR}/report_browser)
set_tests_properties(report_browser PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:" TIMEOUT 300 LABELS "report;browser"
                     ENVIRONMENT "${PARZ_SCRIPT_TEST_ENV}")

# examples/foreign_model.cpp, the renderers outside the kernel held to the model and the
# simulator, on small sleeping frames (a few seconds): its output is a bench's, not asserted
# beyond its shape, but the example must run.
add_test(NAME foreign_model_smoke COMMAND foreign_model --renderers sleep-none,sleep-proportional --threads 1,4 --repeat 1
         --frame-ms 20)
set_tests_properties(foreign_model_smoke PROPERTIES TIMEOUT 300 LABELS "bench"
                     PASS_REGULAR_EXPRESSION "foreign_summary[^\n]*sleep-none.*foreign_summary[^\n]*sleep-proportional")

# bench/device_validate.sh, the script a session with a 16-core device runs, on a small
# generated scene at P = 1, 2 (a few seconds), so that it works when a device is lent.
add_test(NAME device_validate_smoke COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/device_validate_smoke.sh $<TARGET_FILE:parzsweep>
         ${CMAKE_CURRENT_BINARY_DIR}/device_validate_smoke)
set_tests_properties(device_validate_smoke PROPERTIES TIMEOUT 300 LABELS "bench" ENVIRONMENT "${PARZ_SCRIPT_TEST_ENV}")

# render --distribute under mpirun (skips with a line when MPI is absent). Under the address
# sanitizer one case of each kind, with leak detection off: OpenMPI's own start-up allocations
# are still held at exit and LeakSanitizer would report them against us.
if(PARZ_SANITIZE)
  add_test(NAME mpi_render COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0
           ${CMAKE_CURRENT_SOURCE_DIR}/mpi_render.sh $<TARGET_FILE:parzsweep> ${CMAKE_CURRENT_BINARY_DIR}/mpi_render quick)
else()
  add_test(NAME mpi_render COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/mpi_render.sh $<TARGET_FILE:parzsweep>
           ${CMAKE_CURRENT_BINARY_DIR}/mpi_render)
endif()
# RUN_SERIAL: alone on this 2-core machine. Beside ctest's other job, OpenMPI's abort of the
# failing-rank case outlived its 60 s twice (2026-12-20, 2026-12-25), where alone it ends in
# 0.4-0.5 s (14 runs here on 2026-12-25, 2 of them with mpirun itself crashing, rc 139).
set_tests_properties(mpi_render PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:" TIMEOUT 600 LABELS "mpi" RUN_SERIAL TRUE)

# The Python module's binding tests (pytest), when the module is built.
if(TARGET _parzsweep)
  add_test(NAME python_tests COMMAND ${PARZ_PYTHON_EXE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python_tests PROPERTIES TIMEOUT 600 LABELS "python"
    ENVIRONMENT "PYTHONPATH=${PARZ_PYTHON_DIR};PARZSWEEP_CLI=$<TARGET_FILE:parzsweep>;PARZ_SOURCE_DIR=${PROJECT_SOURCE_DIR};PARZ_BUILD_DIR=${PROJECT_BINARY_DIR};${PARZ_SCRIPT_TEST_ENV}")
else()
  add_test(NAME python_tests COMMAND ${CMAKE_COMMAND} -E echo
           "SKIPPED: the Python module is not built here (a sanitizer build, or pybind11 not found: scripts/bootstrap installs pybind11-dev)")
  set_tests_properties(python_tests PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED:" LABELS "python")
endif()
