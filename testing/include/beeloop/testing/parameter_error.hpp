#pragma once
/// Expectations on beeloop::ParameterError, the error a plugin throws from
/// DoConfigure for a value its schema cannot refuse by itself:
///
///   EXPECT_THAT([&] { plugin.component->Configure(params); },
///               ThrowsParameterError("window_px", HasSubstr("odd")));

#include <gmock/gmock.h>

#include <exception>
#include <string>

#include "beeloop/core/errors.hpp"

namespace beeloop::testing {

/// Matches a ParameterError that names `key` and whose message matches
/// `message` (a string, or a matcher such as HasSubstr).
template <typename MessageMatcher>
auto IsParameterError(const std::string& key, MessageMatcher message) {
  return ::testing::AllOf(
      ::testing::Property("key", &ParameterError::key, ::testing::Eq(key)),
      ::testing::ResultOf([](const ParameterError& e) { return std::string(e.what()); },
                          ::testing::MatcherCast<std::string>(message)));
}

/// Matches a callable that throws a ParameterError naming `key` whose
/// message matches `message`; a different exception, or none, fails with
/// what was thrown instead.
template <typename MessageMatcher>
auto ThrowsParameterError(const std::string& key, MessageMatcher message) {
  return ::testing::Throws<ParameterError>(IsParameterError(key, message));
}

/// The same for any message: only the key is checked.
inline auto ThrowsParameterError(const std::string& key) {
  return ThrowsParameterError(key, ::testing::_);
}

}  // namespace beeloop::testing
