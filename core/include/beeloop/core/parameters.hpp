#pragma once
/// Validated parameter values handed to a component's Configure.

#include <cstdint>
#include <initializer_list>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "beeloop/core/errors.hpp"
#include "beeloop/core/geometry.hpp"
#include "beeloop/core/plugin_abi.hpp"

namespace beeloop {

using ParamType = abi::ParamType;
using ParamSpec = abi::ParamSpec;
using ParamValue = std::variant<bool, std::int64_t, double, std::string, std::vector<double>>;

[[nodiscard]] const char* ToString(ParamType type);

/// The parameters of one component, already checked against its declared
/// schema by the framework: every declared key is present (defaults filled
/// in), types and ranges are right. Getters throw ParameterError when a
/// plugin asks for a key it did not declare (a plugin bug).
class ParameterSet {
 public:
  ParameterSet() = default;

  void Set(const std::string& key, ParamValue value) { values_[key] = std::move(value); }
  /// Where a value came from ("hover.yaml:12:5", "default", "--set"), for error messages.
  void SetOrigin(const std::string& key, std::string origin) { origins_[key] = std::move(origin); }
  [[nodiscard]] std::string Origin(const std::string& key) const;

  [[nodiscard]] bool Has(const std::string& key) const { return values_.count(key) != 0; }
  [[nodiscard]] bool GetBool(const std::string& key) const;
  [[nodiscard]] std::int64_t GetInt(const std::string& key) const;
  [[nodiscard]] double GetDouble(const std::string& key) const;
  [[nodiscard]] const std::string& GetString(const std::string& key) const;
  [[nodiscard]] const std::vector<double>& GetDoubleList(const std::string& key) const;
  /// A list parameter of exactly three numbers (a position, a roll/pitch/yaw,
  /// principal moments) as a Vec3; ParameterError naming the key otherwise.
  [[nodiscard]] Vec3 GetVec3(const std::string& key) const;

  /// A string parameter declared with `choices`, as its enumerator. A value
  /// outside `choices` (possible in a set made by hand, not by the framework)
  /// is a ParameterError that lists the allowed values, never a silent default.
  template <typename Enum>
  [[nodiscard]] Enum GetChoice(
      const std::string& key,
      std::initializer_list<std::pair<std::string_view, Enum>> choices) const {
    const std::string& value = GetString(key);
    std::string allowed;
    for (const auto& [name, e] : choices) {
      if (name == value) return e;
      allowed += (allowed.empty() ? "" : ", ") + std::string(name);
    }
    throw ParameterError(key, "expected one of " + allowed + ", found '" + value + "'");
  }

  [[nodiscard]] const std::map<std::string, ParamValue>& values() const { return values_; }

 private:
  template <typename T>
  const T& Get(const std::string& key, const char* type_name) const;

  std::map<std::string, ParamValue> values_;
  std::map<std::string, std::string> origins_;
};

/// The value as YAML flow text (used for resolved configs and docs).
[[nodiscard]] std::string FormatParamValue(const ParamValue& value);

}  // namespace beeloop
