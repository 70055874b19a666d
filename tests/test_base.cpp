// parz::base: the errors' one table of exit codes, PARZ_CHECK, and user text in messages.
#include <catch2/catch.hpp>

#include <filesystem>
#include <new>
#include <system_error>

#include "parz/base/error.hpp"
#include "parz/base/text.hpp"
#include "parz/scheduling/registry.hpp"
#include "parz/scheduling/rect.hpp"
#include "parz/scheduling/threads.hpp"

using namespace parz;

namespace {
int exit_of(const std::exception& e) { return classify_error(e).exit_code(); }
}  // namespace

TEST_CASE("every error class has its documented exit code", "[unit][base]") {
  CHECK(exit_of(InputError("x")) == 1);
  CHECK(exit_of(std::bad_alloc()) == 1);
  CHECK(exit_of(sched::ThreadLimitError("x")) == 1);  // the threads asked for, past the system's limits
  CHECK(exit_of(UsageError("x")) == 2);
  CHECK(exit_of(sched::PolicyError("x")) == 2);
  CHECK(exit_of(sched::TileGridError("x")) == 2);
  CHECK(exit_of(OutputError("x")) == 3);
  CHECK(exit_of(std::filesystem::filesystem_error("x", std::make_error_code(std::errc::no_space_on_device))) == 3);
  CHECK(exit_of(InternalError("x")) == 4);
  // a standard exception that no code of ours named is a bug, not bad input
  CHECK(exit_of(std::invalid_argument("x")) == 4);
  CHECK(exit_of(std::runtime_error("x")) == 4);
  CHECK(std::string(classify_error(InternalError("x")).label) == "internal error");
  CHECK(std::string(classify_error(InputError("x")).label) == "error");
  // the standard bases stay catchable as before
  CHECK_THROWS_AS(throw UsageError("x"), std::invalid_argument);
  CHECK_THROWS_AS(throw InternalError("x"), std::logic_error);
}

TEST_CASE("PARZ_CHECK names the condition, the place and the message", "[unit][base]") {
  CHECK_NOTHROW([] { PARZ_CHECK(1 + 1 == 2, "arithmetic"); }());
  int evaluated = 0;
  PARZ_CHECK(++evaluated == 1, "once");  // the condition is evaluated exactly once
  CHECK(evaluated == 1);
  try {
    const int n = 3;
    PARZ_CHECK(n < 2, "n is " + std::to_string(n));
    FAIL("PARZ_CHECK did not throw");
  } catch (const InternalError& e) {
    const std::string m = e.what();
    CHECK_THAT(m, Catch::StartsWith("test_base.cpp:"));
    CHECK_THAT(m, Catch::Contains("check `n < 2` failed: n is 3"));
  }
}

TEST_CASE("user text in a message is one line of bounded length", "[unit][base]") {
  CHECK(short_text("abc") == "abc");
  CHECK(short_text(std::string("a\0b\n", 4)) == "a\\x00b\\x0a");
  CHECK(short_text(std::string(100, 'x'), 10) == std::string(10, 'x') + "... (100 bytes)");
  CHECK(short_text("\xff") == "\\xff");
}
