#include "beeloop/core/parameters.hpp"

#include <fmt/format.h>

#include <sstream>

namespace beeloop {

const char* ToString(ParamType type) {
  switch (type) {
    case ParamType::kBool:
      return "bool";
    case ParamType::kInt:
      return "int";
    case ParamType::kDouble:
      return "double";
    case ParamType::kString:
      return "string";
    case ParamType::kDoubleList:
      return "list of double";
  }
  return "unknown";
}

std::string ParameterSet::Origin(const std::string& key) const {
  auto it = origins_.find(key);
  return it == origins_.end() ? std::string("default") : it->second;
}

template <typename T>
const T& ParameterSet::Get(const std::string& key, const char* type_name) const {
  auto it = values_.find(key);
  if (it == values_.end()) {
    throw ParameterError(key, fmt::format("parameter '{}' was not declared by the plugin "
                                          "(a plugin bug: add it to the ParamSpec array)",
                                          key));
  }
  if (const T* value = std::get_if<T>(&it->second)) return *value;
  throw ParameterError(
      key,
      fmt::format("parameter '{}' is not a {} (plugin asked for the wrong type)", key, type_name));
}

bool ParameterSet::GetBool(const std::string& key) const { return Get<bool>(key, "bool"); }
std::int64_t ParameterSet::GetInt(const std::string& key) const {
  return Get<std::int64_t>(key, "int");
}
double ParameterSet::GetDouble(const std::string& key) const {
  auto it = values_.find(key);
  // An int is a valid double: YAML users write `fov_deg: 90`.
  if (it != values_.end()) {
    if (const auto* i = std::get_if<std::int64_t>(&it->second)) return static_cast<double>(*i);
  }
  return Get<double>(key, "double");
}
const std::string& ParameterSet::GetString(const std::string& key) const {
  return Get<std::string>(key, "string");
}
const std::vector<double>& ParameterSet::GetDoubleList(const std::string& key) const {
  return Get<std::vector<double>>(key, "list of double");
}

Vec3 ParameterSet::GetVec3(const std::string& key) const {
  const std::vector<double>& v = GetDoubleList(key);
  if (v.size() != 3)
    throw ParameterError(key, fmt::format("expected 3 numbers, found {}", v.size()));
  return {v[0], v[1], v[2]};
}

namespace {
std::string FormatDouble(double v) {
  // Shortest text that reads back to the same double, so resolved configs
  // reproduce runs bit for bit.
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}
}  // namespace

std::string FormatParamValue(const ParamValue& value) {
  struct Visitor {
    std::string operator()(bool b) const { return b ? "true" : "false"; }
    std::string operator()(std::int64_t i) const { return std::to_string(i); }
    std::string operator()(double d) const { return FormatDouble(d); }
    std::string operator()(const std::string& s) const {
      std::string out = "\"";
      for (char c : s) {
        if (c == '"' || c == '\\') out += '\\';
        out += c;
      }
      return out + "\"";
    }
    std::string operator()(const std::vector<double>& list) const {
      std::string out = "[";
      for (std::size_t i = 0; i < list.size(); ++i) {
        if (i) out += ", ";
        out += FormatDouble(list[i]);
      }
      return out + "]";
    }
  };
  return std::visit(Visitor{}, value);
}

}  // namespace beeloop
