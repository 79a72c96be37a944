// The one always-on check for programmer misuse, POSEMEND_CHECK (core/error.h), which nn/ uses too
// since its own macro was folded into it (issue 10 item 2): its exception type, its text, and
// that a passing check never builds its message.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "core/error.h"
#include "nn/tensor.h"

namespace test_check {

using namespace posemend;

namespace {

// Throws through the macro at a line the test knows.
int g_line = 0;
void fail_with(const std::string& detail) {
  g_line = __LINE__ + 1;
  POSEMEND_CHECK(detail.size() > 1000, detail);
}

}  // namespace

TEST(Check, ThrowsCheckErrorNamingFileLineAndDetail) {
  try {
    fail_with("the frame holds 111 floats, expected 112");
    ADD_FAILURE() << "a failed check did not throw";
  } catch (const CheckError& e) {
    EXPECT_EQ(std::string(e.what()), std::string(__FILE__) + ":" + std::to_string(g_line) +
                                         ": the frame holds 111 floats, expected 112");
  }
  // Both the callers that catch std::invalid_argument (nn's former ShapeError) and those that
  // catch std::logic_error (the former POSEMEND_CHECK) still see it.
  EXPECT_THROW(fail_with("x"), std::invalid_argument);
  EXPECT_THROW(fail_with("x"), std::logic_error);
}

TEST(Check, WithoutDetailTheConditionIsTheMessage) {
  try {
    g_line = __LINE__ + 1;
    POSEMEND_CHECK(g_line < 0, "");
    ADD_FAILURE() << "a failed check did not throw";
  } catch (const CheckError& e) {
    EXPECT_EQ(std::string(e.what()), std::string(__FILE__) + ":" + std::to_string(g_line) + ": check failed: g_line < 0");
  }
}

TEST(Check, APassingCheckDoesNotBuildItsMessage) {
  int built = 0;
  const auto message = [&built] {
    ++built;
    return std::string("never needed");
  };
  POSEMEND_CHECK(built == 0, message());
  EXPECT_EQ(built, 0);
  EXPECT_THROW(POSEMEND_CHECK(built == 1, message()), CheckError);
  EXPECT_EQ(built, 1);
}

// nn's checks are the same check: a GEMM with shapes that do not conform throws CheckError with
// nn's file, the line and the shapes.
TEST(Check, NnShapeChecksAreTheSameCheck) {
  nn::Matrix a = nn::Matrix::Zero(2, 3), b = nn::Matrix::Zero(4, 5), c = nn::Matrix::Zero(2, 5);
  try {
    nn::gemm(false, false, 1.0f, a, b, 0.0f, c);
    ADD_FAILURE() << "a 2 x 3 by 4 x 5 product was accepted";
  } catch (const CheckError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("nn/gemm.cpp:"), std::string::npos) << what;
    EXPECT_NE(what.find("gemm: op(A) is 2 x 3, op(B) is 4 x 5"), std::string::npos) << what;
  }
}

}  // namespace test_check
