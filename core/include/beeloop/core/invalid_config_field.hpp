#pragma once
/// The error a domain library's configuration check throws (header-only, so a
/// library needs core's headers but not its code).

#include <stdexcept>
#include <string>
#include <utility>

namespace beeloop {

/// A configuration value a model refuses. field() names the member of the
/// model's config struct, so that the plugin that filled it can blame the
/// parameter it came from (throwing ParameterError with its own key).
class InvalidConfigField : public std::invalid_argument {
 public:
  InvalidConfigField(std::string field, const std::string& what)
      : std::invalid_argument(what), field_(std::move(field)) {}
  [[nodiscard]] const std::string& field() const { return field_; }

 private:
  std::string field_;
};

}  // namespace beeloop
