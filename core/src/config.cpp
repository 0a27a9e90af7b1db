#include "beeloop/core/config.hpp"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "beeloop/core/regular_file.hpp"
#include "beeloop/core/slots.hpp"
#include "beeloop/core/yaml_bounds.hpp"

namespace beeloop {

namespace fs = std::filesystem;

namespace {

/// Length of the well-formed UTF-8 sequence at `s[i]` (1 to 4) with its code
/// point in `*cp`, or 0 when the bytes there are not one (a stray
/// continuation byte, an overlong form, a surrogate, past U+10FFFF, cut short).
std::size_t Utf8At(const std::string& s, std::size_t i, char32_t* cp) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const unsigned char lead = b(0);
  std::size_t n = 0;
  char32_t v = 0, least = 0;
  if (lead < 0x80) {
    *cp = lead;
    return 1;
  } else if ((lead & 0xe0) == 0xc0) {
    n = 2, v = lead & 0x1f, least = 0x80;
  } else if ((lead & 0xf0) == 0xe0) {
    n = 3, v = lead & 0x0f, least = 0x800;
  } else if ((lead & 0xf8) == 0xf0) {
    n = 4, v = lead & 0x07, least = 0x10000;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    if ((b(k) & 0xc0) != 0x80) return 0;
    v = (v << 6) | (b(k) & 0x3f);
  }
  if (v < least || v > 0x10ffff || (v >= 0xd800 && v <= 0xdfff)) return 0;
  *cp = v;
  return n;
}

/// `s` with every character that is not printable in YAML's sense written as
/// an escape; with `quotes`, `"` and `\` too (the inside of a double-quoted
/// scalar).
std::string Escaped(const std::string& s, bool quotes) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    char32_t cp = 0;
    const std::size_t n = Utf8At(s, i, &cp);
    if (n == 0) {
      // Not a character, so no escape stands for it (\xNN is U+00NN). yaml-cpp
      // passes such bytes through unchanged, which keeps the value.
      out.push_back(s[i++]);
      continue;
    }
    switch (cp) {
      case '"':
      case '\\':
        if (quotes) out.push_back('\\');
        out.push_back(static_cast<char>(cp));
        break;
      case '\0':
        out += "\\0";
        break;
      case '\a':
        out += "\\a";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\v':
        out += "\\v";
        break;
      case '\f':
        out += "\\f";
        break;
      case '\r':
        out += "\\r";
        break;
      case 0x1b:
        out += "\\e";
        break;
      default:
        if (cp < 0x20 || (cp >= 0x7f && cp <= 0x9f)) {
          // C0 and C1 controls, DEL, and NEL (U+0085, a line break in YAML 1.1).
          out += fmt::format("\\x{:02X}", static_cast<unsigned>(cp));
        } else if (cp == 0x2028 || cp == 0x2029 || cp == 0xfeff || cp == 0xfffe || cp == 0xffff) {
          // Line and paragraph separators (line breaks to some readers), the
          // byte-order mark and the non-characters.
          out += fmt::format("\\u{:04X}", static_cast<unsigned>(cp));
        } else {
          out.append(s, i, n);
        }
    }
    i += n;
  }
  return out;
}

/// A key or plugin name as it reads best: plain when it is an identifier that
/// YAML reads back as the same text, double-quoted otherwise.
std::string YamlName(const std::string& s) {
  const bool plain =
      !s.empty() && (std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_') &&
      std::all_of(s.begin(), s.end(),
                  [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }) &&
      s != "null" && s != "Null" && s != "NULL";
  return plain ? s : YamlDoubleQuoted(s);
}

}  // namespace

std::string YamlDoubleQuoted(const std::string& text) { return '"' + Escaped(text, true) + '"'; }

std::string EchoText(const std::string& text) {
  constexpr std::size_t kMaxEcho = 80;
  std::string shown = Escaped(text, false);
  if (shown.size() <= kMaxEcho) return shown;
  std::size_t cut = kMaxEcho;
  // Not inside a UTF-8 sequence: back up over continuation bytes.
  while (cut > 0 && (static_cast<unsigned char>(shown[cut]) & 0xc0) == 0x80) --cut;
  return fmt::format("{}... ({} bytes)", shown.substr(0, cut), text.size());
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::uintmax_t kMaxConfigBytes = 1 << 20;

ParamInfo Setting(const char* name, ParamType type, const char* unit, const char* def, double lo,
                  double hi, std::vector<std::string> choices, const char* doc) {
  ParamInfo p;
  p.name = name;
  p.type = type;
  p.unit = unit;
  p.required = def == nullptr;
  p.default_value = def == nullptr ? "" : def;
  p.min = lo;
  p.max = hi;
  p.choices = std::move(choices);
  p.doc = doc;
  return p;
}

/// `file:line:column`, or just `file` when the mark is unknown (a problem of the whole file).
std::string FileLocation(const std::string& file, const YAML::Mark& mark) {
  if (mark.is_null() || mark.line < 0) return file;
  return fmt::format("{}:{}:{}", file, mark.line + 1, mark.column + 1);
}

std::string Location(const std::string& file, const YAML::Mark& mark) {
  if (mark.is_null() || mark.line < 0) return fmt::format("{}: (from --set)", file);
  // yaml-cpp marks are 0-based; editors count from 1.
  return fmt::format("{}:{}:{}", file, mark.line + 1, mark.column + 1);
}

[[noreturn]] void Fail(const std::string& file, const YAML::Mark& mark, const std::string& what) {
  throw ConfigError(fmt::format("{}: {}", Location(file, mark), what));
}

/// YAML 1.1's words for a bool, as a run configuration takes them; nullopt for any other.
std::optional<bool> ParseBoolText(const std::string& text) {
  if (text == "true" || text == "True" || text == "yes" || text == "on") return true;
  if (text == "false" || text == "False" || text == "no" || text == "off") return false;
  return std::nullopt;
}

std::string Found(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Scalar:
      return fmt::format("'{}'", EchoText(node.Scalar()));
    case YAML::NodeType::Sequence:
      return node.size() == 0 ? "an empty sequence" : "a sequence";
    case YAML::NodeType::Map:
      return node.size() == 0 ? "an empty mapping" : "a mapping";
    default:
      return "an undefined node";
  }
}

std::string Expected(const ParamInfo& p) {
  std::string s = ToString(p.type);
  if (!p.choices.empty()) s = fmt::format("one of {}", fmt::join(p.choices, ", "));
  bool lo = !std::isnan(p.min), hi = !std::isnan(p.max);
  if (lo && hi)
    s += fmt::format(" in [{}, {}]", p.min, p.max);
  else if (lo)
    s += fmt::format(" >= {}", p.min);
  else if (hi)
    s += fmt::format(" <= {}", p.max);
  if (!p.unit.empty()) s += fmt::format(" ({})", p.unit);
  return s;
}

/// Levenshtein distance, for "did you mean" hints on misspelt keys and plugins.
std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string Suggest(const std::string& key, const std::vector<std::string>& known) {
  std::string best;
  std::size_t best_d = 3;  // only suggest close matches
  for (const auto& k : known) {
    // A missing unit suffix ("resolution" for "resolution_px") is the commonest slip.
    std::size_t d = k.rfind(key + "_", 0) == 0 ? 1 : EditDistance(key, k);
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  return best.empty() ? std::string() : fmt::format(" (did you mean '{}'?)", best);
}

bool ParseDouble(const std::string& text, double* out) {
  if (text.empty()) return false;
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  double v = 0;
  in >> v;
  if (in.fail() || !in.eof()) return false;
  *out = v;
  return std::isfinite(v);
}

bool ParseInt(const std::string& text, std::int64_t* out) {
  if (text.empty()) return false;
  std::size_t used = 0;
  try {
    long long v = std::stoll(text, &used, 10);
    if (used != text.size()) return false;
    *out = v;
    return true;
  } catch (...) {
    return false;
  }
}

void CheckRange(const ParamInfo& p, double v, const std::string& file, const YAML::Mark& mark,
                const std::string& key, const YAML::Node& node) {
  if ((!std::isnan(p.min) && v < p.min) || (!std::isnan(p.max) && v > p.max)) {
    Fail(file, mark,
         fmt::format("{}: expected {}, found {} (out of range)", key, Expected(p), Found(node)));
  }
}

ParamValue ConvertValue(const YAML::Node& node, const ParamInfo& p, const std::string& file,
                        const std::string& key) {
  const YAML::Mark mark = node.Mark();
  auto wrong = [&]() -> ParamValue {
    Fail(file, mark, fmt::format("{}: expected {}, found {}", key, Expected(p), Found(node)));
  };
  if (p.type == ParamType::kDoubleList) {
    if (!node.IsSequence()) return wrong();
    std::vector<double> values;
    for (const auto& item : node) {
      double v = 0;
      if (!item.IsScalar() || !ParseDouble(item.Scalar(), &v)) {
        Fail(file, item.Mark(),
             fmt::format("{}: expected a number in the list, found {}", key, Found(item)));
      }
      CheckRange(p, v, file, item.Mark(), key, item);
      values.push_back(v);
    }
    return values;
  }
  if (!node.IsScalar()) return wrong();
  const std::string& text = node.Scalar();
  switch (p.type) {
    case ParamType::kBool:
      if (const std::optional<bool> b = ParseBoolText(text)) return *b;
      return wrong();
    case ParamType::kInt: {
      std::int64_t v = 0;
      if (!ParseInt(text, &v)) return wrong();
      CheckRange(p, static_cast<double>(v), file, mark, key, node);
      return v;
    }
    case ParamType::kDouble: {
      double v = 0;
      if (!ParseDouble(text, &v)) return wrong();
      CheckRange(p, v, file, mark, key, node);
      return v;
    }
    case ParamType::kString:
      if (!p.choices.empty() &&
          std::find(p.choices.begin(), p.choices.end(), text) == p.choices.end()) {
        Fail(file, mark,
             fmt::format("{}: expected {}, found '{}'{}", key, Expected(p), EchoText(text),
                         Suggest(text, p.choices)));
      }
      return text;
    case ParamType::kDoubleList:
      break;
  }
  return wrong();
}

/// A sub-section's name when `name` is a key inside one ("emulator" for
/// "emulator.stall_rate"), else empty. A parameter declared with a dotted
/// name is written in YAML under its sub-section: `emulator: {stall_rate: 0.1}`.
std::string SubSectionOf(const std::string& name) {
  const auto dot = name.find('.');
  return dot == std::string::npos ? std::string() : name.substr(0, dot);
}

ParameterSet Validate(const YAML::Node& map, const std::vector<ParamInfo>& schema,
                      const std::string& file, const std::string& section,
                      const std::set<std::string>& skip) {
  ParameterSet out;
  std::vector<std::string> names;  // keys at the section's level, sub-sections once
  std::set<std::string> sub_sections;
  for (const auto& p : schema) {
    const std::string sub = SubSectionOf(p.name);
    if (sub.empty()) {
      names.push_back(p.name);
    } else if (sub_sections.insert(sub).second) {
      names.push_back(sub);
    }
  }
  // Every value by its full (dotted) name, with the key's node for errors.
  std::map<std::string, YAML::Node> given;
  auto check_keys = [&](const YAML::Node& level, const std::string& where,
                        const std::vector<std::string>& expected, const std::string& prefix) {
    std::set<std::string> seen;
    for (const auto& kv : level) {
      const std::string key = kv.first.Scalar();
      // yaml-cpp keeps the first of two equal keys; a silently ignored line is worse than an
      // error.
      if (!seen.insert(key).second) {
        Fail(file, kv.first.Mark(), fmt::format("{}: key '{}' appears twice", where, key));
      }
      if (prefix.empty() && skip.count(key)) continue;
      if (std::find(expected.begin(), expected.end(), key) == expected.end()) {
        Fail(file, kv.first.Mark(),
             fmt::format(
                 "{}: unknown key '{}'{}; expected one of: {}", where, key, Suggest(key, expected),
                 expected.empty() ? "(none)" : fmt::format("{}", fmt::join(expected, ", "))));
      }
      if (prefix.empty() && sub_sections.count(key)) continue;  // read below
      given[prefix + key] = kv.second;
    }
  };
  check_keys(map, section, names, "");
  for (const std::string& sub : sub_sections) {
    const YAML::Node node = map[sub];
    if (!node.IsDefined() || node.IsNull()) continue;
    const std::string where = section + "." + sub;
    if (!node.IsMap()) {
      Fail(file, node.Mark(),
           fmt::format("{}: expected a mapping of keys (a sub-section), found {}", where,
                       Found(node)));
    }
    std::vector<std::string> inner;
    for (const auto& p : schema) {
      if (SubSectionOf(p.name) == sub) inner.push_back(p.name.substr(sub.size() + 1));
    }
    check_keys(node, where, inner, sub + ".");
  }
  for (const auto& p : schema) {
    const std::string dotted = section + "." + p.name;
    const auto it = given.find(p.name);
    const YAML::Node node = it == given.end() ? YAML::Node() : it->second;
    if (node.IsDefined() && !node.IsNull()) {
      out.Set(p.name, ConvertValue(node, p, file, dotted));
      out.SetOrigin(p.name, Location(file, node.Mark()));
    } else if (p.required) {
      Fail(file, map.Mark(),
           fmt::format("{}: missing required key '{}' (expected {}: {})", section, p.name,
                       Expected(p), p.doc));
    } else {
      YAML::Node def;
      try {
        def = YAML::Load(p.default_value);
      } catch (const YAML::Exception& e) {
        throw ConfigError(
            fmt::format("plugin bug: default of {} is not YAML: {}", dotted, e.what()));
      }
      out.Set(p.name, ConvertValue(def, p, "default of", dotted));
      out.SetOrigin(p.name, "default");
    }
  }
  return out;
}

/// `run.plugin_path`: a folder or a sequence of folders, each resolved
/// against the config file's folder and made absolute.
std::vector<fs::path> ReadPluginPath(const YAML::Node& run, const fs::path& config_path) {
  const std::string file = config_path.string();
  std::vector<fs::path> out;
  const YAML::Node node = run["plugin_path"];
  if (!node.IsDefined() || node.IsNull()) return out;
  std::vector<YAML::Node> entries;
  if (node.IsScalar()) {
    entries.push_back(node);
  } else if (node.IsSequence()) {
    for (const auto& e : node) entries.push_back(e);
  } else {
    Fail(file, node.Mark(),
         fmt::format("run.plugin_path: expected a folder or a sequence of folders, found {}",
                     Found(node)));
  }
  std::error_code ec;
  const fs::path base = fs::absolute(config_path, ec).parent_path();
  for (const auto& e : entries) {
    if (!e.IsScalar() || e.Scalar().empty()) {
      Fail(file, e.Mark(),
           fmt::format("run.plugin_path: expected a folder name, found {}",
                       e.IsScalar() ? std::string("an empty string") : Found(e)));
    }
    const fs::path dir(e.Scalar());
    out.push_back((dir.is_absolute() ? dir : base / dir).lexically_normal());
  }
  return out;
}

YAML::Node ParseFile(const fs::path& path) {
  const std::string file = path.string();
  const std::string text = ReadYamlText(path, "a YAML mapping with a 'run' section");
  YAML::Node root;
  if (const auto problem = ParseOneYamlDocument(text, &root)) {
    throw ConfigError(fmt::format("{}: {}", FileLocation(file, problem->mark), problem->what));
  }
  if (root.IsNull())
    throw ConfigError(fmt::format(
        "{}:1:1: the file holds no YAML document; expected a mapping with a 'run' section", file));
  if (!root.IsMap()) {
    Fail(file, root.Mark(),
         fmt::format("expected a mapping of sections (run, environment, sensor, flow, controller, "
                     "plant), found {}",
                     Found(root)));
  }
  return root;
}

/// A copy with no source marks, so errors about it say "from --set".
YAML::Node WithoutMarks(const YAML::Node& node) {
  if (node.IsScalar()) return YAML::Node(node.Scalar());
  if (node.IsSequence()) {
    YAML::Node seq(YAML::NodeType::Sequence);
    for (const auto& item : node) seq.push_back(WithoutMarks(item));
    return seq;
  }
  if (node.IsMap()) {
    YAML::Node map(YAML::NodeType::Map);
    for (const auto& kv : node) map[kv.first.Scalar()] = WithoutMarks(kv.second);
    return map;
  }
  return YAML::Node();
}

/// One VALUE of a command-line KEY=VALUE option, parsed as one YAML document
/// (`what` names the option in errors). Empty and null are refused: in a
/// file, `key:` means "the default", but on the command line `key=` is a
/// value lost (a shell variable that was not set); `empty_string` shows how
/// to ask for an empty string instead.
YAML::Node ParseOptionValue(const std::string& value, const std::string& what,
                            const std::string& empty_string) {
  YAML::Node parsed;
  if (const auto problem = ParseOneYamlDocument(value, &parsed)) {
    throw ConfigError(fmt::format("{}: the value is not valid here: {}", what, problem->what));
  }
  if (parsed.IsNull()) {
    throw ConfigError(fmt::format(
        "{}: expected a value after '=', found {}; leave the option out for the default, or "
        "write {} for an empty string (the shell must keep the quotes)",
        what, value.empty() ? "nothing" : fmt::format("'{}' (null)", EchoText(value)),
        empty_string));
  }
  return WithoutMarks(parsed);
}

void ApplyOverride(YAML::Node& root, const std::string& text, const std::string& file) {
  const auto eq = text.find('=');
  const auto dot = text.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq || dot == 0 ||
      dot + 1 == eq) {
    throw ConfigError(fmt::format(
        "--set '{}': expected SECTION.KEY=VALUE, e.g. sensor.resolution_px=64", EchoText(text)));
  }
  const std::string section = text.substr(0, dot);
  const std::string key = text.substr(dot + 1, eq - dot - 1);
  const std::string value = text.substr(eq + 1);
  if (section == "run" && (!root["run"].IsDefined() || root["run"].IsNull())) {
    root["run"] = YAML::Node(YAML::NodeType::Map);  // `run` is optional in the file
  }
  if (!root[section].IsDefined() || !root[section].IsMap()) {
    throw ConfigError(
        fmt::format("--set '{}': {} has no section '{}'", EchoText(text), file, EchoText(section)));
  }
  YAML::Node parsed = ParseOptionValue(value, "--set '" + EchoText(text) + "'",
                                       "--set '" + EchoText(section + "." + key) + "=\"\"'");
  if (const std::string sub = SubSectionOf(key); !sub.empty()) {
    // sensor.emulator.stall_rate=1: the key `stall_rate` of the sub-section `emulator`.
    YAML::Node level = root[section][sub];
    if (!level.IsDefined() || level.IsNull()) {
      root[section][sub] = YAML::Node(YAML::NodeType::Map);
    } else if (!level.IsMap()) {
      throw ConfigError(fmt::format("--set '{}': {}.{} is not a sub-section in {}", EchoText(text),
                                    EchoText(section), EchoText(sub), file));
    }
    root[section][sub][key.substr(sub.size() + 1)] = parsed;
    return;
  }
  root[section][key] = parsed;
}

/// An entry of `sensors:`, until its plugins are validated.
struct PendingSensor {
  std::string name;
  YAML::Node sensor;  ///< the entry without name, frame_rate_hz and flow
  YAML::Node flow;
  YAML::Node frame_rate;
  bool has_frame_rate = false;  ///< without one: the loop rate
  YAML::Node enabled;           ///< `enabled: false` leaves the entry out
  bool has_enabled = false;
  YAML::Mark mark;
};

bool IsSensorName(const std::string& name) {
  if (name.empty() || name.size() > 32 || !std::islower(static_cast<unsigned char>(name[0]))) {
    return false;
  }
  return std::all_of(name.begin(), name.end(), [](char c) {
    return std::islower(static_cast<unsigned char>(c)) ||
           std::isdigit(static_cast<unsigned char>(c)) || c == '_';
  });
}

/// `sensors:` in place of `sensor:` and `flow:`: checks the list, puts the
/// first entry's sensor and flow into the root's `sensor` and `flow` sections
/// (so that everything that reads one sensor reads it, overrides included),
/// and returns every entry, the first too.
std::vector<PendingSensor> ExpandSensorList(YAML::Node& root, const std::string& file) {
  const YAML::Node list = root["sensors"];
  if (root[ISensor::kSlot].IsDefined() || root[IFlow::kSlot].IsDefined()) {
    Fail(file, list.Mark(),
         "sensors: give either a `sensors:` list or the one-sensor `sensor:` and `flow:` "
         "sections, not both");
  }
  if (!list.IsSequence() || list.size() == 0) {
    Fail(file, list.Mark(),
         fmt::format("sensors: expected a list of one or more sensors (each a mapping with name, "
                     "plugin and flow), found {}",
                     Found(list)));
  }
  std::vector<PendingSensor> out;
  for (const YAML::Node& entry : list) {
    if (!entry.IsMap()) {
      Fail(file, entry.Mark(),
           fmt::format("sensors: expected each entry to be a mapping with name, plugin and flow, "
                       "found {}",
                       Found(entry)));
    }
    PendingSensor p;
    p.mark = entry.Mark();
    const YAML::Node name = entry["name"];
    if (!name.IsDefined() || !name.IsScalar()) {
      Fail(file, entry.Mark(),
           "sensors: an entry has no 'name: NAME' (its columns and metadata are prefixed by it)");
    }
    p.name = name.Scalar();
    if (!IsSensorName(p.name)) {
      Fail(file, name.Mark(),
           fmt::format("sensors: name '{}': expected up to 32 lower-case letters, digits and _, "
                       "starting with a letter",
                       EchoText(p.name)));
    }
    for (const PendingSensor& other : out) {
      if (other.name == p.name) {
        Fail(file, name.Mark(), fmt::format("sensors: name '{}' is given twice", p.name));
      }
    }
    if (!entry["plugin"].IsDefined()) {
      Fail(file, entry.Mark(),
           fmt::format("sensors: {}: missing 'plugin: NAME' (see `beeloop plugins`)", p.name));
    }
    // (A missing key of a const node is not a node to copy: test before taking.)
    const bool has_flow = entry["flow"].IsDefined();
    if (has_flow) p.flow = entry["flow"];
    if (!has_flow || !p.flow.IsMap()) {
      Fail(file, has_flow ? p.flow.Mark() : entry.Mark(),
           fmt::format("sensors: {}: expected 'flow: {{plugin: NAME, ...}}', the flow plugin "
                       "that reads it",
                       p.name));
    }
    if (entry["frame_rate_hz"].IsDefined()) {
      p.frame_rate = entry["frame_rate_hz"];
      p.has_frame_rate = true;
    }
    if (entry["enabled"].IsDefined()) {
      p.enabled = entry["enabled"];
      p.has_enabled = true;
    }
    p.sensor = YAML::Node(YAML::NodeType::Map);
    std::set<std::string> keys;
    for (const auto& kv : entry) {
      const std::string key = kv.first.Scalar();
      if (!keys.insert(key).second) {
        Fail(file, kv.first.Mark(),
             fmt::format("sensors: {}: key '{}' appears twice", p.name, EchoText(key)));
      }
      if (key == "name" || key == "flow" || key == "frame_rate_hz" || key == "enabled") continue;
      p.sensor[kv.first] = kv.second;
    }
    out.push_back(p);
  }
  root[ISensor::kSlot] = out.front().sensor;
  root[IFlow::kSlot] = out.front().flow;
  root.remove("sensors");
  return out;
}

/// `sensors.NAME.KEY=VALUE` (or `sensors.NAME.flow.KEY=VALUE`): applied to
/// the entry's own sections; the first entry's are the root's slots.
void ApplySensorOverride(YAML::Node& root, std::vector<PendingSensor>& sensors,
                         const std::string& text, const std::string& file,
                         OnPluginChange on_plugin_change) {
  const std::string prefix = "sensors.";
  const auto eq = text.find('=');
  const auto dot = text.find('.', prefix.size());
  if (eq == std::string::npos || dot == std::string::npos || dot > eq) {
    throw ConfigError(fmt::format(
        "--set '{}': expected sensors.NAME.KEY=VALUE, e.g. sensors.ventral.resolution_px=32",
        EchoText(text)));
  }
  if (sensors.empty()) {
    throw ConfigError(fmt::format("--set '{}': {} has no `sensors:` list", EchoText(text), file));
  }
  const std::string name = text.substr(prefix.size(), dot - prefix.size());
  const std::string rest = text.substr(dot + 1);
  auto it = std::find_if(sensors.begin(), sensors.end(),
                         [&](const PendingSensor& p) { return p.name == name; });
  if (it == sensors.end()) {
    std::vector<std::string> names;
    for (const PendingSensor& p : sensors) names.push_back(p.name);
    throw ConfigError(fmt::format("--set '{}': no sensor named '{}' in {}'s sensors: {}",
                                  EchoText(text), EchoText(name), file, fmt::join(names, ", ")));
  }
  if (rest.rfind("frame_rate_hz=", 0) == 0) {
    it->frame_rate = ParseOptionValue(rest.substr(rest.find('=') + 1),
                                      "--set '" + EchoText(text) + "'", "a number");
    it->has_frame_rate = true;
    return;
  }
  if (rest.rfind("enabled=", 0) == 0) {
    it->enabled = ParseOptionValue(rest.substr(rest.find('=') + 1),
                                   "--set '" + EchoText(text) + "'", "true or false");
    it->has_enabled = true;
    return;
  }
  const bool flow = rest.rfind("flow.", 0) == 0;
  const std::string translated = flow ? rest : std::string(ISensor::kSlot) + "." + rest;
  // A section (or sub-section) the file gives two entries by an anchor is one
  // node in both: an override would change both, so it is refused.
  {
    const std::string key =
        flow ? rest.substr(5, rest.find('=') - 5) : rest.substr(0, rest.find('='));
    const std::string sub = SubSectionOf(key);
    const auto section_of = [&](const PendingSensor& e) {
      const YAML::Node n = flow ? e.flow : e.sensor;
      return sub.empty() || !n[sub].IsDefined() ? n : n[sub];
    };
    const YAML::Node target = section_of(*it);
    for (const PendingSensor& other : sensors) {
      if (&other == &*it || !section_of(other).is(target)) continue;
      throw ConfigError(fmt::format(
          "--set '{}': sensors {} and {} share this section through an anchor in {}; an "
          "override would change both: write it out in each",
          EchoText(text), it->name, other.name, file));
    }
  }
  YAML::Node sections(YAML::NodeType::Map);
  if (it == sensors.begin()) {
    sections = root;
  } else {
    sections[ISensor::kSlot] = it->sensor;
    sections[IFlow::kSlot] = it->flow;
  }
  // Another plugin for the entry's sensor or flow: as for `SLOT.plugin`,
  // a replay drops the keys the recorded plugin had.
  const std::string slot = flow ? IFlow::kSlot : ISensor::kSlot;
  const std::string plugin_key = slot + ".plugin=";
  if (on_plugin_change == OnPluginChange::kDropParameters && translated.rfind(plugin_key, 0) == 0 &&
      sections[slot]["plugin"].IsScalar() &&
      sections[slot]["plugin"].Scalar() != translated.substr(plugin_key.size())) {
    YAML::Node fresh(YAML::NodeType::Map);
    fresh["plugin"] = sections[slot]["plugin"];
    sections[slot] = fresh;
  }
  ApplyOverride(sections, translated, file);
  if (it == sensors.begin()) return;
  it->sensor = sections[ISensor::kSlot];
  it->flow = sections[IFlow::kSlot];
}

/// A class with an abi::ClassParamsHook: its declared parameters are read
/// first, the keys it does not declare left for the hook, which is then asked
/// for the rest from the string values; `sc.info` becomes the whole list.
void AddClassParams(const YAML::Node& node, const std::string& where, const std::string& file,
                    SlotConfig& sc) {
  std::set<std::string> skip = {"plugin"};
  for (const auto& kv : node) {
    const std::string key = kv.first.Scalar();
    const bool declared = std::any_of(
        sc.info->params.begin(), sc.info->params.end(),
        [&](const ParamInfo& p) { return p.name == key || SubSectionOf(p.name) == key; });
    if (!declared) skip.insert(key);
  }
  const ParameterSet own = Validate(node, sc.info->params, file, where, skip);
  std::vector<std::pair<std::string, std::string>> strings;
  for (const auto& [key, value] : own.values()) {
    if (const auto* text = std::get_if<std::string>(&value)) strings.emplace_back(key, *text);
  }
  std::vector<ParamInfo> more;
  try {
    more = PluginLoader::MoreParams(*sc.info, strings);
  } catch (const PluginError& e) {
    // "KEY: why" is reported at KEY's line.
    const std::string message = e.what();
    YAML::Mark mark = node.Mark();
    for (const auto& [key, value] : strings) {
      if (message.rfind(key + ": ", 0) == 0 && node[key].IsDefined()) mark = node[key].Mark();
    }
    Fail(file, mark, fmt::format("{}.{}", where, message));
  }
  auto info = std::make_shared<ClassInfo>(*sc.info);
  for (auto& p : more) info->params.push_back(std::move(p));
  sc.own_info = info;
  sc.info = info.get();
}

/// A slot's section: its plugin looked up and its parameters validated.
/// `where` names it in errors (`sensor`, `sensors.ventral.flow`).
SlotConfig ReadSlot(const YAML::Node& node, const std::string& slot, const std::string& where,
                    const YAML::Mark& mark, PluginLoader& loader, const std::string& file) {
  if (!node.IsDefined() || node.IsNull()) {
    Fail(file, mark,
         fmt::format("missing required section '{}': expected a mapping with "
                     "'plugin: NAME' (see `beeloop plugins`)",
                     where));
  }
  if (!node.IsMap()) {
    Fail(file, node.Mark(),
         fmt::format("{}: expected a mapping with 'plugin: NAME', found {}", where, Found(node)));
  }
  YAML::Node plugin = node["plugin"];
  if (!plugin.IsDefined() || !plugin.IsScalar()) {
    Fail(file, node.Mark(),
         fmt::format("{}: missing 'plugin: NAME' (see `beeloop plugins`)", where));
  }
  SlotConfig sc;
  sc.plugin = plugin.Scalar();
  try {
    sc.info = &loader.Find(slot, sc.plugin);
  } catch (const PluginError& e) {
    std::vector<std::string> names;
    for (const auto& c : loader.Classes()) {
      if (c.slot == slot) names.push_back(c.name);
    }
    Fail(file, plugin.Mark(),
         fmt::format("{}.plugin: {}{}", where, e.what(), Suggest(sc.plugin, names)));
  }
  if (sc.info->class_params_hook != nullptr) AddClassParams(node, where, file, sc);
  sc.params = Validate(node, sc.info->params, file, where, {"plugin"});
  return sc;
}

/// loop_rate_hz / a sensor's frame_rate_hz: a whole number of ticks per frame.
int FrameDivisor(const PendingSensor& sensor, double loop_rate_hz, bool first,
                 const std::string& file) {
  if (!sensor.has_frame_rate) return 1;
  double rate = 0;
  if (!sensor.frame_rate.IsScalar() || !ParseDouble(sensor.frame_rate.Scalar(), &rate) ||
      !(rate > 0)) {
    Fail(file, sensor.frame_rate.Mark(),
         fmt::format("sensors: {}: frame_rate_hz: expected a positive number, found {}",
                     sensor.name, Found(sensor.frame_rate)));
  }
  const double ticks = loop_rate_hz / rate;
  const double whole = std::round(ticks);
  if (first ? std::abs(rate - loop_rate_hz) > 1e-9 * loop_rate_hz
            : (whole < 1 || std::abs(ticks - whole) > 1e-9 * ticks)) {
    Fail(file, sensor.frame_rate.Mark(),
         fmt::format("sensors: {}: frame_rate_hz: expected {} (run.loop_rate_hz divided by a "
                     "whole number{}), found {}",
                     sensor.name, first ? fmt::format("{}", loop_rate_hz) : "the loop rate",
                     first ? "; the first sensor runs at the loop rate" : "", rate));
  }
  return static_cast<int>(whole);
}

/// Drops the entries with `enabled: false` (after the overrides, so that a
/// sweep can switch sensors on and off) and returns them, checked. When the
/// first entry is off, the first one left takes its place in the `sensor`
/// and `flow` slots; at least one must be left.
std::vector<PendingSensor> DropDisabledSensors(YAML::Node& root,
                                               std::vector<PendingSensor>* sensors,
                                               const std::string& file) {
  std::vector<PendingSensor> dropped;
  if (sensors->empty()) return dropped;
  std::vector<PendingSensor> kept;
  for (PendingSensor& p : *sensors) {
    std::optional<bool> on = true;
    if (p.has_enabled) {
      on = p.enabled.IsScalar() ? ParseBoolText(p.enabled.Scalar()) : std::nullopt;
      if (!on) {
        Fail(file, p.enabled.Mark(),
             fmt::format("sensors: {}: enabled: expected true or false, found {}", p.name,
                         Found(p.enabled)));
      }
    }
    (*on ? kept : dropped).push_back(p);
  }
  if (kept.empty()) {
    Fail(file, sensors->front().mark,
         "sensors: every entry has enabled: false; at least one sensor must run");
  }
  if (!dropped.empty() && dropped.front().name == sensors->front().name) {
    // The first entry's sections live in the root's slots; the first entry
    // left is the body's first sensor now. (Removed before they are set
    // again: assigning to a node yaml-cpp already holds would change the
    // dropped entry's copy too, which shares it.)
    dropped.front().sensor = root[ISensor::kSlot];
    dropped.front().flow = root[IFlow::kSlot];
    root.remove(ISensor::kSlot);
    root.remove(IFlow::kSlot);
    root[ISensor::kSlot] = kept.front().sensor;
    root[IFlow::kSlot] = kept.front().flow;
  }
  *sensors = std::move(kept);
  return dropped;
}

}  // namespace

std::string ReadYamlText(const fs::path& path, const std::string& expected) {
  const std::string file = path.string();
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    throw ConfigError(fmt::format("{}: is a directory; expected a YAML file ({})", file, expected));
  }
  if (const auto problem = NotARegularFile(path)) {
    throw ConfigError(fmt::format("{}: cannot read: {}", file, *problem));
  }
  auto size = fs::file_size(path, ec);
  if (ec) throw ConfigError(fmt::format("{}: cannot read: {}", file, ec.message()));
  if (size == 0)
    throw ConfigError(fmt::format("{}:1:1: the file is empty; expected {}", file, expected));
  if (size > kMaxConfigBytes) {
    throw ConfigError(fmt::format("{}: {} bytes is too large for a configuration (limit {} bytes)",
                                  file, size, kMaxConfigBytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) {
    throw ConfigError(fmt::format("{}: cannot read: {}", file, std::strerror(errno)));
  }
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Find binary garbage before yaml-cpp does: it reports it poorly.
  int line = 1, column = 1;
  for (unsigned char c : text) {
    if (c == 0 || (c < 0x20 && c != '\n' && c != '\r' && c != '\t')) {
      throw ConfigError(fmt::format("{}:{}:{}: expected YAML text, found binary byte 0x{:02x}",
                                    file, line, column, c));
    }
    if (c == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return text;
}

const std::vector<ParamInfo>& RunSettingsSchema() {
  using T = ParamType;
  static const std::vector<ParamInfo> kSchema = {
      Setting("duration_s", T::kDouble, "s", "120", 1e-3, 1e7, {}, "Virtual time to simulate"),
      Setting("loop_rate_hz", T::kDouble, "Hz", "100", 1, 1e4, {},
              "Sensing, flow and control rate"),
      Setting(
          "plant_rate_hz", T::kDouble, "Hz", "10000", 1, 1e7, {},
          "Physics integration rate; rounded up so a loop period holds a whole number of steps"),
      Setting("latency_s", T::kDouble, "s", "0", 0, 10, {},
              "Sensing-to-actuation latency; rounded to plant steps. Commands are held (ZOH)"),
      Setting("seed", T::kInt, "", "1", 0, 9007199254740992.0, {},
              "Run seed; each component gets its own seed derived from it"),
      Setting("clock", T::kString, "", "\"auto\"", kNaN, kNaN, {"auto", "virtual", "real_time"},
              "virtual: as fast as possible; real_time: paced to CLOCK_MONOTONIC; auto: real_time "
              "when a hardware plugin is loaded"),
      Setting("deadline_policy", T::kString, "", "\"auto\"", kNaN, kNaN,
              {"auto", "fail", "warn", "ignore"},
              "Real-time runs only: what a run that misses more than max_deadline_miss_fraction "
              "of its deadlines does. fail: status missed_deadlines, exit 1; warn: a warning; "
              "auto: fail when a hardware plugin is loaded, else warn"),
      Setting("max_deadline_miss_fraction", T::kDouble, "", "0.01", 0, 1, {},
              "Fraction of ticks allowed to end after their period (real-time runs)"),
      Setting("max_blind_s", T::kDouble, "s", "1", 1e-3, 1e7, {},
              "Longest run of blind frames (no usable texture: a covered lens, a saturated "
              "chip) before the run ends with status sensor_blind, exit 1"),
      Setting("flow_gain_band", T::kDouble, "", "2", 0, 1e6, {},
              "A hardware sensor's calibration pans: the factor by which each measured flow "
              "gain may differ from the model's (the same pans on the rendering, without the "
              "chip); outside it the run is refused. 0 = no check"),
      Setting("output_dir", T::kString, "", "\"\"", kNaN, kNaN, {},
              "Run folder; empty = runs/<config file name>. Relative to the working directory"),
      Setting("record_every", T::kInt, "ticks", "1", 1, 1e6, {},
              "Record one row every N loop ticks"),
      Setting("record_frames", T::kBool, "", "false", kNaN, kNaN, {},
              "Keep every sensor frame, with the loop's flow and command, in frames.bfl (a "
              "further sensor's in frames-NAME.bfl) "
              "(docs/recording.md); `beeloop replay` runs other plugins on them"),
      Setting("progress", T::kString, "", "\"auto\"", kNaN, kNaN, {"auto", "on", "off"},
              "Progress line on stderr; auto = only when stderr is a terminal"),
      Setting("plot", T::kBool, "", "true", kNaN, kNaN, {}, "Draw plot.png into the run folder"),
      Setting("metrics_axis", T::kString, "", "\"x\"", kNaN, kNaN, {"x", "z"},
              "World axis of the wind disturbance for the max-velocity and convergence metrics"),
      Setting("convergence_threshold_mps", T::kDouble, "m/s", "0.1", 0, 100, {},
              "Convergence: |velocity| stays under this (paper Section IV: 0.1 m/s)"),
      Setting("convergence_hold_s", T::kDouble, "s", "0.5", 0, 1e4, {},
              "Convergence: ...for this long (paper Section IV: 0.5 s)"),
      Setting("limit_cycle_psidot_radps", T::kDouble, "rad/s", "0.5", 1e-6, 1e3, {},
              "metrics.json settling: a psi' oscillation above this over the final window is a "
              "limit cycle (X' uses convergence_threshold_mps)"),
      Setting(
          "calibrate_flow_gain", T::kString, "", "\"auto\"", kNaN, kNaN, {"auto", "off"},
          "auto: pan the body before the run to measure the flow gain G when the controller asks "
          "for it (paper Section II-E)"),
      Setting("calibration_speed_mps", T::kDouble, "m/s", "1", 1e-3, 100, {},
              "Speed of the calibration pan (paper: 1 m/s)"),
      Setting("calibration_duration_s", T::kDouble, "s", "0.5", 1e-3, 100, {},
              "Duration of each calibration pan (horizontal, vertical, then yaw)"),
      Setting("calibration_yaw_rate_radps", T::kDouble, "rad/s", "1", 1e-3, 100, {},
              "Yaw rate of the calibration turn that measures the flow of rotation alone"),
  };
  return kSchema;
}

RunConfig LoadRunConfig(const fs::path& path, const std::vector<std::string>& overrides,
                        PluginLoader& loader, OnPluginChange on_plugin_change) {
  const std::string file = path.string();
  YAML::Node root = ParseFile(path);
  // The optional slot: left out, it is the default plugin; `imu: NAME` is
  // short for `imu: {plugin: NAME}`. Done first, so that --set imu.KEY=VALUE
  // finds a section to set in.
  {
    YAML::Node imu = root[IImu::kSlot];
    if (!imu.IsDefined() || imu.IsNull()) {
      YAML::Node section(YAML::NodeType::Map);
      section["plugin"] = kDefaultImuPlugin;
      root[IImu::kSlot] = section;
    } else if (imu.IsScalar()) {
      YAML::Node section(YAML::NodeType::Map);
      section["plugin"] = imu;  // the node itself, with its mark: errors point at its line
      root[IImu::kSlot] = section;
    }
  }
  // Several sensors: the first entry becomes the sensor and flow slots.
  std::vector<PendingSensor> sensors;
  if (root["sensors"].IsDefined()) sensors = ExpandSensorList(root, file);
  if (on_plugin_change == OnPluginChange::kDropParameters) {
    for (const auto& o : overrides) {
      const auto dot = o.find('.');
      const auto eq = o.find('=');
      if (dot == std::string::npos || eq == std::string::npos || dot > eq) continue;
      if (o.compare(dot + 1, eq - dot - 1, "plugin") != 0) continue;
      const std::string slot = o.substr(0, dot);
      const YAML::Node section = root[slot];
      if (slot == "run" || !section.IsMap() || !section["plugin"].IsScalar() ||
          section["plugin"].Scalar() == o.substr(eq + 1)) {
        continue;
      }
      YAML::Node fresh(YAML::NodeType::Map);
      fresh["plugin"] = section["plugin"];  // replaced by the override below
      root[slot] = fresh;
    }
  }
  for (const auto& o : overrides) {
    if (o.rfind("sensors.", 0) == 0) {
      ApplySensorOverride(root, sensors, o, file, on_plugin_change);
    } else {
      ApplyOverride(root, o, file);
    }
  }
  const std::vector<PendingSensor> disabled_sensors = DropDisabledSensors(root, &sensors, file);

  std::vector<std::string> sections = {"run"};
  for (const auto& s : SlotNames()) sections.push_back(s);
  std::set<std::string> seen_sections;
  for (const auto& kv : root) {
    const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
    if (!seen_sections.insert(key).second) {
      Fail(file, kv.first.Mark(), fmt::format("section '{}' appears twice", key));
    }
    if (std::find(sections.begin(), sections.end(), key) == sections.end()) {
      Fail(file, kv.first.Mark(),
           fmt::format("unknown section '{}'{}; expected: {}", key, Suggest(key, sections),
                       fmt::join(sections, ", ")));
    }
  }
  RunConfig config;
  config.source = path;
  config.overrides = overrides;
  YAML::Node run = root["run"];
  if (!run.IsDefined() || run.IsNull()) {
    run = YAML::Node(YAML::NodeType::Map);
  } else if (!run.IsMap()) {
    Fail(file, run.Mark(),
         fmt::format("run: expected a mapping of settings, found {}", Found(run)));
  }
  // run.plugin_path is read before the rest: the plugins it names are what
  // the slots below are looked up in.
  config.plugin_path = ReadPluginPath(run, path);
  if (!config.plugin_path.empty())
    loader.PrependSearchFolders(config.plugin_path, "run.plugin_path");
  config.run = Validate(run, RunSettingsSchema(), file, "run", {"plugin_path"});
  {
    const double ticks =
        std::round(config.run.GetDouble("duration_s") * config.run.GetDouble("loop_rate_hz"));
    if (ticks < 1 || ticks > 1e9) {
      throw ConfigError(fmt::format(
          "{}: run.duration_s: expected between one loop period ({} s) and 1e9 periods, found {} s",
          config.run.Origin("duration_s"), 1.0 / config.run.GetDouble("loop_rate_hz"),
          config.run.GetDouble("duration_s")));
    }
  }

  for (const auto& slot : SlotNames()) {
    config.slots.emplace(slot, ReadSlot(root[slot], slot, slot, root.Mark(), loader, file));
  }
  if (!sensors.empty()) {
    const double loop_rate_hz = config.run.GetDouble("loop_rate_hz");
    config.first_sensor_name = sensors.front().name;
    (void)FrameDivisor(sensors.front(), loop_rate_hz, true, file);
    for (std::size_t i = 1; i < sensors.size(); ++i) {
      const PendingSensor& p = sensors[i];
      SensorChannelConfig c;
      c.name = p.name;
      c.frame_divisor = FrameDivisor(p, loop_rate_hz, false, file);
      c.sensor = ReadSlot(p.sensor, ISensor::kSlot, "sensors." + p.name, p.mark, loader, file);
      c.flow = ReadSlot(p.flow, IFlow::kSlot, "sensors." + p.name + ".flow", p.mark, loader, file);
      config.extra_sensors.push_back(std::move(c));
    }
    // A sensor switched off is checked all the same: a sweep that switches
    // it on should not be the first to find its typo.
    for (const PendingSensor& p : disabled_sensors) {
      (void)FrameDivisor(p, loop_rate_hz, false, file);
      (void)ReadSlot(p.sensor, ISensor::kSlot, "sensors." + p.name, p.mark, loader, file);
      (void)ReadSlot(p.flow, IFlow::kSlot, "sensors." + p.name + ".flow", p.mark, loader, file);
    }
  }
  return config;
}

ParameterSet ValidateSlotParameters(const std::string& yaml_text, const std::string& section,
                                    const ClassInfo& info) {
  YAML::Node root;
  if (const auto problem = ParseOneYamlDocument(yaml_text, &root)) {
    throw ConfigError(fmt::format("{}: parameters: {}", section, problem->what));
  }
  YAML::Node node = root[section];
  if (!node.IsDefined() || node.IsNull()) node = YAML::Node(YAML::NodeType::Map);
  return Validate(node, info.params, "command line", section, {});
}

ParameterSet ValidateKeyValueParameters(const std::vector<std::string>& key_values,
                                        const std::string& option, const ClassInfo& info) {
  // Built node by node, never by pasting text: a value holding ": " or a line
  // break stays one value (and is then checked against its type), as with --set.
  YAML::Node node(YAML::NodeType::Map);
  for (const std::string& kv : key_values) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw ConfigError(fmt::format("{} '{}': expected KEY=VALUE", option, EchoText(kv)));
    }
    const std::string key = kv.substr(0, eq);
    const std::string sub = SubSectionOf(key);
    if (!sub.empty() && !node[sub].IsDefined()) node[sub] = YAML::Node(YAML::NodeType::Map);
    YAML::Node level = sub.empty() ? node : node[sub];
    const std::string name = sub.empty() ? key : key.substr(sub.size() + 1);
    if (!level.IsMap() || level[name].IsDefined()) {
      throw ConfigError(
          fmt::format("{} '{}': '{}' is given twice", option, EchoText(kv), EchoText(key)));
    }
    level[name] = ParseOptionValue(kv.substr(eq + 1), fmt::format("{} '{}'", option, EchoText(kv)),
                                   fmt::format("{} '{}=\"\"'", option, EchoText(key)));
  }
  return Validate(node, info.params, "command line", option, {});
}

std::string ResolvedConfigYaml(const RunConfig& config) {
  // Comments carry text from the command line: quoted like values, so that a
  // line break in it cannot end the comment and start YAML.
  std::string out = fmt::format("# Resolved configuration: {} with every default filled in.\n",
                                YamlDoubleQuoted(config.source.string()));
  for (const auto& o : config.overrides) out += fmt::format("# --set {}\n", YamlDoubleQuoted(o));
  // A section's keys at `indent`; `head` is the line that opens it (empty: none).
  auto emit_keys = [&](const std::string& indent, const ParameterSet& params,
                       const std::string& plugin) {
    if (!plugin.empty()) out += fmt::format("{}plugin: {}\n", indent, YamlName(plugin));
    // Sorted by name, so a sub-section's keys come together.
    std::string open_sub;
    for (const auto& [key, value] : params.values()) {
      const auto* text = std::get_if<std::string>(&value);
      const std::string formatted = text ? YamlDoubleQuoted(*text) : FormatParamValue(value);
      const std::string sub = SubSectionOf(key);
      if (sub.empty()) {
        out += fmt::format("{}{}: {}\n", indent, YamlName(key), formatted);
        continue;
      }
      if (sub != open_sub) out += fmt::format("{}{}:\n", indent, YamlName(sub));
      open_sub = sub;
      out += fmt::format("{}  {}: {}\n", indent, YamlName(key.substr(sub.size() + 1)), formatted);
    }
  };
  auto emit = [&](const std::string& section, const ParameterSet& params,
                  const std::string& plugin) {
    out += section + ":\n";
    emit_keys("  ", params, plugin);
  };
  // `sensors:` as a list: each entry's sensor keys, then its flow's.
  auto emit_sensor = [&](const std::string& name, int divisor, const SlotConfig& sensor,
                         const SlotConfig& flow) {
    out += fmt::format("  - name: {}\n", YamlName(name));
    if (divisor > 1) {
      out += fmt::format("    frame_rate_hz: {}\n",
                         FormatParamValue(config.run.GetDouble("loop_rate_hz") / divisor));
    }
    emit_keys("    ", sensor.params, sensor.plugin);
    out += "    flow:\n";
    emit_keys("      ", flow.params, flow.plugin);
  };
  emit("run", config.run, "");
  if (!config.plugin_path.empty()) {
    std::vector<std::string> dirs;
    for (const auto& d : config.plugin_path) dirs.push_back(YamlDoubleQuoted(d.string()));
    out += fmt::format("  plugin_path: [{}]\n", fmt::join(dirs, ", "));
  }
  for (const auto& slot : SlotNames()) {
    const auto& sc = config.slots.at(slot);
    if (!config.first_sensor_name.empty() && (slot == ISensor::kSlot || slot == IFlow::kSlot)) {
      if (slot == IFlow::kSlot) continue;
      out += "sensors:\n";
      emit_sensor(config.first_sensor_name, 1, sc, config.slots.at(IFlow::kSlot));
      for (const SensorChannelConfig& c : config.extra_sensors) {
        emit_sensor(c.name, c.frame_divisor, c.sensor, c.flow);
      }
      continue;
    }
    emit(slot, sc.params, sc.plugin);
  }
  return out;
}

namespace {
std::string Bound(double v) { return std::isnan(v) ? std::string() : fmt::format("{}", v); }

void ParamTable(std::string& out, const std::vector<ParamInfo>& params) {
  if (params.empty()) {
    out += "No parameters.\n\n";
    return;
  }
  out += "| key | type | unit | default | range | description |\n|---|---|---|---|---|---|\n";
  for (const auto& p : params) {
    std::string range;
    if (!p.choices.empty())
      range = fmt::format("{}", fmt::join(p.choices, " \\| "));
    else if (!std::isnan(p.min) || !std::isnan(p.max))
      range = fmt::format("[{}, {}]", Bound(p.min), Bound(p.max));
    out += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", p.name, ToString(p.type), p.unit,
                       p.required ? "**required**" : fmt::format("`{}`", p.default_value), range,
                       p.doc);
  }
  out += "\n";
}
}  // namespace

std::string ConfigurationReferenceMarkdown(PluginLoader& loader) {
  std::string out =
      "# Configuration reference\n\n"
      "Generated by `beeloop plugins --reference` from the parameter declarations compiled into\n"
      "the framework and each plugin; do not edit by hand. A configuration file has a `run`\n"
      "section and one section per slot naming its `plugin`; any key below can be overridden\n"
      "on the command line with `--set SECTION.KEY=VALUE`.\n\n"
      "A key named `GROUP.KEY` (the `emulator.` keys of `centeye_firefly`) belongs to the\n"
      "sub-section `GROUP`: in a file it is written `GROUP:` with `KEY: VALUE` indented under it,\n"
      "and on the command line `--set SECTION.GROUP.KEY=VALUE`.\n\n"
      "VALUE is one YAML value, checked against the key's type. Quote a string that YAML would "
      "read\notherwise: `--set 'run.output_dir=\"a: b\"'`. An empty or null VALUE (`key=`, "
      "`key=~`,\n`key=null`) is an error rather than the default; an empty string is written "
      "`--set 'key=\"\"'`\n(the shell must keep the quotes). A run's resolved `config.yaml` "
      "writes every string\ndouble-quoted, with line breaks and control characters escaped "
      "(`\\n`, `\\t`, `\\xNN`), so it always\nloads again to the same values.\n\n"
      "## Several sensors: `sensors`\n\n"
      "In place of `sensor:` and `flow:`, a list `sensors:` puts one or more sensors on the body.\n"
      "Each entry is a sensor plugin's section with keys of its own: `name` (lower-case\n"
      "letters, digits and `_`; its columns and metadata are prefixed by it), `flow` (the section\n"
      "of the flow plugin that reads it) and, optionally, `frame_rate_hz` (`run.loop_rate_hz`\n"
      "divided by a whole number: a frame every N ticks, its flow held between them) and\n"
      "`enabled` (`false` leaves the entry out of the run, though it is still checked; a sweep\n"
      "varies the number of sensors with `sensors.NAME.enabled`). The first entry that is on\n"
      "runs at the loop rate and fills the `sensor` and `flow` slots, so the calibration\n"
      "pans, the controller's `flow` and every one-sensor reader see it; `--set sensor.KEY` and\n"
      "`--set flow.KEY` still reach it. Any entry's key is overridden with\n"
      "`--set sensors.NAME.KEY=VALUE`, its flow's with `--set sensors.NAME.flow.KEY=VALUE`, and\n"
      "sweep axes take the same keys. A run's `config.yaml` lists the sensors that ran. With\n"
      "`run.record_frames` each sensor after the first keeps\n"
      "its frames in `frames-NAME.bfl` (`beeloop replay RUN --sensor NAME`).\n\n"
      "## run\n\n";
  ParamTable(out, RunSettingsSchema());
  out +=
      "`plugin_path` (optional): a folder, or a list of folders, of plugin libraries, searched "
      "before `BEELOOP_PLUGIN_PATH` and the bundled plugins. Relative entries are resolved "
      "against the configuration file's folder; the run's `config.yaml` lists them absolute, so "
      "a run folder finds the same plugins with no environment.\n\n";
  for (const auto& slot : SlotNames()) {
    out += fmt::format("## {} plugins\n\n", slot);
    for (const auto& c : loader.Classes()) {
      if (c.slot != slot) continue;
      out += fmt::format("### `{}`{}\n\n{}\n\n", c.name,
                         c.requires_real_time ? " (hardware, real time)" : "", c.summary);
      ParamTable(out, c.params);
    }
  }
  return out;
}

std::string DescribeClass(const ClassInfo& info) {
  std::string out = fmt::format("{} ({} plugin{})\n  {}\n  library: {}\n", info.name, info.slot,
                                info.requires_real_time ? ", hardware: runs in real time" : "",
                                info.summary, info.library_path.string());
  if (info.params.empty()) return out + "  no parameters\n";
  out += "  parameters:\n";
  for (const auto& p : info.params) {
    out += fmt::format("    {:<28} {}{}\n", p.name, Expected(p),
                       p.required ? ", required" : fmt::format(", default {}", p.default_value));
    out += fmt::format("    {:<28} {}\n", "", p.doc);
  }
  return out;
}

}  // namespace beeloop
