# `import parzsweep` (pybind11, Debian's pybind11-dev): built when pybind11 and Python 3 with
# its headers are found. Debian's interpreter is preferred (its python3-numpy and pytest are
# what scripts/bootstrap installs), even when another python3 comes first on PATH.
if(PARZ_SANITIZE)
  # a sanitized extension cannot load into an uninstrumented interpreter; the C++ it binds is
  # what the sanitizer builds check
  message(STATUS "parzsweep: sanitizer build, the Python module is not built")
  return()
endif()
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "parzsweep: pybind11 not found, the Python module is not built (scripts/bootstrap installs pybind11-dev)")
  return()
endif()
pybind11_add_module(_parzsweep module.cpp)
target_link_libraries(_parzsweep PRIVATE parz_app parz::warnings)
target_compile_definitions(_parzsweep PRIVATE PARZ_VERSION="${PROJECT_VERSION}")
# the package next to the built extension, so PYTHONPATH=build/.../python imports it
set_target_properties(_parzsweep PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/parzsweep)
foreach(f __init__.py __init__.pyi py.typed)  # the package, its type stubs and their PEP 561 marker
  configure_file(parzsweep/${f} ${CMAKE_CURRENT_BINARY_DIR}/parzsweep/${f} COPYONLY)
endforeach()
set(PARZ_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR} CACHE INTERNAL "where `import parzsweep` is built")
set(PARZ_PYTHON_EXE ${Python_EXECUTABLE} CACHE INTERNAL "the interpreter the module is built for")
# Debian's layout: PREFIX/lib/python3/dist-packages (never the multiarch LIBDIR), on sys.path for PREFIX=/usr
install(TARGETS _parzsweep LIBRARY DESTINATION lib/python3/dist-packages/parzsweep)
install(FILES parzsweep/__init__.py parzsweep/__init__.pyi parzsweep/py.typed
        DESTINATION lib/python3/dist-packages/parzsweep)
