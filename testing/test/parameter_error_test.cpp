#include "beeloop/testing/parameter_error.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <stdexcept>

namespace beeloop::testing {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(ParameterErrorTest, MatchesTheKeyAndTheMessage) {
  const auto refuse = [] { throw ParameterError("window_px", "expected an odd number, found 4"); };
  EXPECT_THAT(refuse, ThrowsParameterError("window_px", HasSubstr("odd")));
  EXPECT_THAT(refuse, ThrowsParameterError("window_px", "expected an odd number, found 4"));
  EXPECT_THAT(refuse, ThrowsParameterError("window_px"));
  EXPECT_THAT(refuse, Not(ThrowsParameterError("window", HasSubstr("odd"))));
  EXPECT_THAT(refuse, Not(ThrowsParameterError("window_px", HasSubstr("even"))));
}

TEST(ParameterErrorTest, AnotherErrorOrNoneDoesNotMatch) {
  EXPECT_THAT([] { throw std::runtime_error("window_px"); },
              Not(ThrowsParameterError("window_px")));
  EXPECT_THAT([] { throw ConfigError("window_px: odd"); }, Not(ThrowsParameterError("window_px")));
  EXPECT_THAT([] {}, Not(ThrowsParameterError("window_px")));
}

TEST(ParameterErrorTest, TheMismatchSaysWhatWasThrown) {
  const auto matcher = ThrowsParameterError("window_px", HasSubstr("odd"));
  ::testing::StringMatchResultListener listener;
  const std::function<void()> refuse = [] { throw ParameterError("stride_px", "too big"); };
  EXPECT_FALSE(::testing::ExplainMatchResult(matcher, refuse, &listener));
  EXPECT_THAT(listener.str(), HasSubstr("stride_px"));
}

}  // namespace
}  // namespace beeloop::testing
