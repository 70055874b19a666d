#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>

#include <cstdlib>

namespace {
// The suite tests the code, not the host: on generated scenes of microsecond rects a shared
// host's noise puts the cost model past its goal, and `simulate` would refuse the profile.
// So every command the tests run accepts the model's error (tests/CMakeLists.txt says why it
// is set here); the refusal's own test removes the variable. Not overwritten when set.
const bool accept_model_error = setenv("PARZSWEEP_ACCEPT_MODEL_ERROR", "1", 0) == 0;
}  // namespace
