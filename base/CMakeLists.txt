# parz::base — the bottom of the module graph: the errors and their exit codes
# (error.hpp), user text in messages (text.hpp), strict JSON input (json_input.hpp), outputs
# that are whole or absent (output.hpp) and the memory budget (memory.hpp). Every other module
# may use it; it uses none of them.
parz_add_module(base
  SOURCES src/error.cpp src/text.cpp src/json_input.cpp src/memory.cpp src/output.cpp
  PUBLIC nlohmann_json::nlohmann_json
  EXPORT ${PARZ_EXPORT_SCHEDULING})
