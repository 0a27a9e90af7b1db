#include "sweep.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <variant>

#include "beeloop/core/config.hpp"
#include "beeloop/core/errors.hpp"
#include "beeloop/core/regular_file.hpp"
#include "beeloop/core/yaml_bounds.hpp"

namespace fs = std::filesystem;

namespace beeloop::sweep {
namespace {

/// A grid larger than this is almost certainly a mistake (a typo'd list); a
/// cluster sweep of that size would be split into several files anyway.
constexpr std::size_t kMaxPoints = 1'000'000;

std::string At(const fs::path& file, const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.is_null() || m.line < 0) return file.string();
  return fmt::format("{}:{}:{}", file.string(), m.line + 1, m.column + 1);
}

[[noreturn]] void Fail(const fs::path& file, const YAML::Node& node, const std::string& what) {
  throw ConfigError(fmt::format("{}: {}", At(file, node), what));
}

std::string Kind(const YAML::Node& n) {
  if (n.IsMap()) return n.size() == 0 ? "an empty mapping" : "a mapping";
  if (n.IsSequence()) return n.size() == 0 ? "an empty list" : "a list";
  if (n.IsNull()) return "nothing";
  return fmt::format("'{}'", EchoText(n.Scalar()));
}

/// `SECTION.KEY`, or `sensors.NAME.KEY` for an entry of a `sensors:` list:
/// the forms `--set` takes.
void CheckSettingKey(const fs::path& file, const YAML::Node& key_node) {
  if (!key_node.IsScalar()) Fail(file, key_node, "expected SECTION.KEY, found " + Kind(key_node));
  const std::string& k = key_node.Scalar();
  if (k.rfind("sensors.", 0) == 0) {
    const std::string rest = k.substr(8);
    const auto dot = rest.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == rest.size() ||
        k.find('=') != std::string::npos) {
      Fail(file, key_node,
           fmt::format("expected sensors.NAME.KEY (e.g. sensors.ventral.resolution_px), found '{}'",
                       EchoText(k)));
    }
    return;
  }
  const auto dot = k.find('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == k.size() ||
      k.find('.', dot + 1) != std::string::npos || k.find('=') != std::string::npos) {
    Fail(file, key_node,
         fmt::format("expected SECTION.KEY (e.g. sensor.resolution_px), found '{}'", EchoText(k)));
  }
}

/// The value as `--set` text: YAML's own emitter quotes it where needed, so a
/// value holding ": " stays one string. A list of single values (the value of
/// a list parameter, e.g. controller.poles_real) is written in flow style.
std::string ScalarText(const fs::path& file, const YAML::Node& v, const std::string& where) {
  const bool list =
      v.IsSequence() && v.size() > 0 &&
      std::all_of(v.begin(), v.end(), [](const YAML::Node& e) { return e.IsScalar(); });
  if (!v.IsScalar() && !list) {
    Fail(file, v,
         fmt::format(
             "{}: expected a single value (or a list of them, for a list parameter), found {}",
             where, v.IsSequence() && v.size() > 0 ? "a list of lists or mappings" : Kind(v)));
  }
  YAML::Emitter out;
  if (list) out << YAML::Flow;
  out << v;
  return out.c_str();
}

std::vector<std::string> KeyList(const fs::path& file, const YAML::Node& node,
                                 const std::string& what, const std::vector<Axis>& axes) {
  if (!node.IsSequence()) {
    Fail(file, node,
         fmt::format("plot.{}: expected a list of axis keys, found {}", what, Kind(node)));
  }
  std::vector<std::string> out;
  for (const auto& item : node) {
    if (!item.IsScalar()) Fail(file, item, fmt::format("plot.{}: expected an axis key", what));
    const std::string& k = item.Scalar();
    const bool known =
        std::any_of(axes.begin(), axes.end(), [&](const Axis& a) { return a.key == k; });
    if (!known) {
      std::vector<std::string> names;
      for (const auto& a : axes) names.push_back(a.key);
      Fail(file, item,
           fmt::format("plot.{}: '{}' is not an axis; expected one of: {}", what, k,
                       fmt::join(names, ", ")));
    }
    if (std::find(out.begin(), out.end(), k) != out.end()) {
      Fail(file, item, fmt::format("plot.{}: '{}' appears twice", what, k));
    }
    out.push_back(k);
  }
  return out;
}

/// An axis key with no dot, in lower case: a case axis's name (it is a
/// column of summary.csv, not a setting).
bool IsCaseAxisName(const std::string& k) {
  if (k.empty() || k.size() > 32 || !std::islower(static_cast<unsigned char>(k[0]))) return false;
  return std::all_of(k.begin(), k.end(), [](char c) {
    return std::islower(static_cast<unsigned char>(c)) ||
           std::isdigit(static_cast<unsigned char>(c)) || c == '_';
  });
}

/// `NAME: {CASE: {SECTION.KEY: value, ...}, ...}`: every case's settings
/// checked as `set`'s are, and no key given by `set` or another axis.
Axis ReadCaseAxis(const fs::path& file, const YAML::Node& name_node, const YAML::Node& cases,
                  const std::set<std::string>& fixed_keys, const std::vector<Axis>& axes,
                  std::map<std::string, std::string>* case_keys) {
  const std::string name = name_node.Scalar();
  for (const auto& a : axes) {
    if (a.key == name) Fail(file, name_node, fmt::format("axes: '{}' appears twice", name));
  }
  if (cases.IsSequence()) {
    Fail(file, name_node,
         fmt::format("expected SECTION.KEY (e.g. sensor.resolution_px) before a list of values, "
                     "found '{}'; a name without a dot is a case axis, NAME: {{CASE: "
                     "{{SECTION.KEY: value, ...}}, ...}}",
                     EchoText(name)));
  }
  if (!cases.IsMap() || cases.size() == 0) {
    Fail(file, cases,
         fmt::format("axes.{}: a case axis (a name without a dot) expects a non-empty mapping of "
                     "CASE: {{SECTION.KEY: value, ...}}, found {}",
                     name, Kind(cases)));
  }
  Axis axis{name, {}, {}, {}, true};
  std::set<std::string> own;  // the keys its cases set
  for (const auto& kv : cases) {
    if (!kv.first.IsScalar() || kv.first.Scalar().empty()) {
      Fail(file, kv.first, fmt::format("axes.{}: expected a case name", name));
    }
    const std::string label = kv.first.Scalar();
    if (std::find(axis.labels.begin(), axis.labels.end(), label) != axis.labels.end()) {
      Fail(file, kv.first, fmt::format("axes.{}: case '{}' appears twice", name, label));
    }
    const std::string where = fmt::format("axes.{}.{}", name, label);
    if (!kv.second.IsMap() && !kv.second.IsNull()) {
      Fail(file, kv.second,
           fmt::format("{}: expected a mapping of SECTION.KEY: value ({{}} for the base as it "
                       "is), found {}",
                       where, Kind(kv.second)));
    }
    std::vector<std::string> settings;
    std::set<std::string> keys;
    if (kv.second.IsMap()) {
      for (const auto& setting : kv.second) {
        CheckSettingKey(file, setting.first);
        const std::string key = setting.first.Scalar();
        if (!keys.insert(key).second) {
          Fail(file, setting.first, fmt::format("{}: '{}' appears twice", where, key));
        }
        if (fixed_keys.count(key) != 0) {
          Fail(file, setting.first,
               fmt::format("{}: '{}' is also under set; give it in one place", where, key));
        }
        std::string other;
        if (const auto c = case_keys->find(key); c != case_keys->end()) other = c->second;
        for (const auto& a : axes) {
          if (!a.is_case && a.key == key) other = a.key;
        }
        if (!other.empty()) {
          Fail(file, setting.first,
               fmt::format("{}: '{}' is also swept by axis '{}'; give it in one place", where, key,
                           other));
        }
        own.insert(key);
        settings.push_back(key + "=" + ScalarText(file, setting.second, where + "." + key));
      }
    }
    axis.values.push_back(label);
    axis.labels.push_back(label);
    axis.settings.push_back(std::move(settings));
  }
  for (const auto& key : own) case_keys->emplace(key, name);
  return axis;
}

}  // namespace

std::size_t SweepSpec::PointCount() const {
  std::size_t n = 1;
  for (const auto& a : axes) n *= a.values.size();
  return n;
}

SweepSpec LoadSweepFile(const fs::path& file) {
  const std::string text = ReadYamlText(file, "a sweep: base, set, axes, plot");
  YAML::Node root;
  if (const auto problem = ParseOneYamlDocument(text, &root)) {
    const YAML::Mark& m = problem->mark;
    throw ConfigError(
        m.is_null() || m.line < 0
            ? fmt::format("{}: {}", file.string(), problem->what)
            : fmt::format("{}:{}:{}: {}", file.string(), m.line + 1, m.column + 1, problem->what));
  }
  if (!root.IsMap()) Fail(file, root, "expected a mapping with base, axes (and set, plot)");

  SweepSpec spec;
  spec.file = file;
  std::set<std::string> seen;
  // Found sections. Not default-constructed Nodes: those are defined (null)
  // nodes in yaml-cpp, so "absent" needs a flag.
  std::optional<YAML::Node> base_o, set_o, axes_o, plot_o;
  for (const auto& kv : root) {
    const std::string key = kv.first.Scalar();
    if (!seen.insert(key).second) Fail(file, kv.first, fmt::format("key '{}' appears twice", key));
    if (key == "base") {
      base_o = kv.second;
    } else if (key == "set") {
      set_o = kv.second;
    } else if (key == "axes") {
      axes_o = kv.second;
    } else if (key == "plot") {
      plot_o = kv.second;
    } else {
      Fail(file, kv.first,
           fmt::format("unknown key '{}'; expected one of: base, set, axes, plot", key));
    }
  }
  if (!base_o) {
    Fail(file, root, "missing key 'base' (the run configuration every point starts from)");
  }
  const YAML::Node& base = *base_o;
  if (!base.IsScalar() || base.Scalar().empty()) {
    Fail(file, base, "base: expected the path of a run configuration, found " + Kind(base));
  }
  spec.base = fs::absolute(file).parent_path() / base.Scalar();
  // The error_code forms: a name the system refuses (too long, say) is bad
  // input said by NotARegularFile below, not a filesystem_error thrown here.
  std::error_code ec;
  if (fs::is_directory(spec.base, ec)) {
    Fail(file, base,
         fmt::format("base: {} is a directory; expected a run configuration file",
                     EchoText(spec.base.string())));
  }
  if (const auto problem = NotARegularFile(spec.base)) {
    Fail(file, base, fmt::format("base: {}: {}", *problem, EchoText(spec.base.string())));
  }
  spec.base = fs::weakly_canonical(spec.base, ec);
  if (ec) {
    Fail(file, base, fmt::format("base: {}: {}", ec.message(), EchoText(spec.base.string())));
  }

  std::set<std::string> fixed_keys;
  if (set_o) {
    const YAML::Node& set = *set_o;
    if (!set.IsMap())
      Fail(file, set, "set: expected a mapping of SECTION.KEY: value, found " + Kind(set));
    for (const auto& kv : set) {
      CheckSettingKey(file, kv.first);
      if (!fixed_keys.insert(kv.first.Scalar()).second) {
        Fail(file, kv.first, fmt::format("set: '{}' appears twice", kv.first.Scalar()));
      }
      spec.fixed.push_back(kv.first.Scalar() + "=" +
                           ScalarText(file, kv.second, "set." + kv.first.Scalar()));
    }
  }

  if (!axes_o) Fail(file, root, "missing key 'axes' (a mapping of SECTION.KEY: [values])");
  const YAML::Node& axes = *axes_o;
  if (!axes.IsMap() || axes.size() == 0) {
    // An empty mapping is a mapping: say that it needs an axis.
    Fail(file, axes,
         "axes: expected a non-empty mapping of SECTION.KEY: [values] (at least one axis), found " +
             Kind(axes));
  }
  // Keys a case sets, with the case axis that sets them: a key belongs to
  // one axis (or to `set`), so no point gives it twice.
  std::map<std::string, std::string> case_keys;
  for (const auto& kv : axes) {
    if (kv.first.IsScalar() && IsCaseAxisName(kv.first.Scalar())) {
      Axis axis = ReadCaseAxis(file, kv.first, kv.second, fixed_keys, spec.axes, &case_keys);
      spec.axes.push_back(std::move(axis));
      if (spec.PointCount() > kMaxPoints) {
        Fail(file, kv.first,
             fmt::format("axes: more than {} points; split the sweep into several files",
                         kMaxPoints));
      }
      continue;
    }
    CheckSettingKey(file, kv.first);
    const std::string key = kv.first.Scalar();
    for (const auto& a : spec.axes) {
      if (a.key == key) Fail(file, kv.first, fmt::format("axes: '{}' appears twice", key));
    }
    if (fixed_keys.count(key) != 0) {
      Fail(file, kv.first, fmt::format("axes: '{}' is also under set; give it in one place", key));
    }
    if (const auto c = case_keys.find(key); c != case_keys.end()) {
      Fail(file, kv.first,
           fmt::format("axes: '{}' is also set by the cases of axis '{}'; give it in one place",
                       key, c->second));
    }
    if (!kv.second.IsSequence() || kv.second.size() == 0) {
      Fail(file, kv.second,
           fmt::format("axes.{}: expected a non-empty list of values, found {}", key,
                       Kind(kv.second)));
    }
    Axis axis{key, {}, {}, {}, false};
    for (const auto& v : kv.second) {
      std::string t = ScalarText(file, v, "axes." + key);
      if (std::find(axis.values.begin(), axis.values.end(), t) != axis.values.end()) {
        Fail(file, v, fmt::format("axes.{}: value {} appears twice", key, t));
      }
      axis.settings.push_back({key + "=" + t});
      axis.values.push_back(std::move(t));
      axis.labels.push_back(v.Scalar());
    }
    spec.axes.push_back(std::move(axis));
    if (spec.PointCount() > kMaxPoints) {
      Fail(
          file, kv.first,
          fmt::format("axes: more than {} points; split the sweep into several files", kMaxPoints));
    }
  }

  for (const auto& a : spec.axes) spec.bar_axes.push_back(a.key);
  if (plot_o) {
    const YAML::Node& plot = *plot_o;
    if (!plot.IsMap()) Fail(file, plot, "plot: expected a mapping with panels, bars");
    std::optional<YAML::Node> bars_node;
    for (const auto& kv : plot) {
      const std::string key = kv.first.Scalar();
      if (key == "panels") {
        spec.panel_axes = KeyList(file, kv.second, "panels", spec.axes);
        if (spec.panel_axes.size() > 2) {
          Fail(file, kv.second, "plot.panels: expected at most two axes (rows, columns)");
        }
      } else if (key == "bars") {
        spec.bar_axes = KeyList(file, kv.second, "bars", spec.axes);
        bars_node = kv.second;
      } else {
        Fail(file, kv.first, fmt::format("plot: unknown key '{}'; expected panels, bars", key));
      }
    }
    for (const auto& p : spec.panel_axes) {
      if (bars_node &&
          std::find(spec.bar_axes.begin(), spec.bar_axes.end(), p) != spec.bar_axes.end()) {
        Fail(file, *bars_node, fmt::format("plot: '{}' is both a panel and a bar axis", p));
      }
    }
    if (!bars_node) {
      std::erase_if(spec.bar_axes, [&](const std::string& k) {
        return std::find(spec.panel_axes.begin(), spec.panel_axes.end(), k) !=
               spec.panel_axes.end();
      });
    }
  }
  return spec;
}

std::vector<Point> ExpandGrid(const SweepSpec& spec) {
  const std::size_t n = spec.PointCount();
  const int width = std::max<int>(3, static_cast<int>(fmt::format("{}", n - 1).size()));
  std::vector<Point> points(n);
  for (std::size_t i = 0; i < n; ++i) {
    Point& p = points[i];
    p.index = i;
    p.id = fmt::format("p{:0{}}", i, width);
    p.overrides = spec.fixed;
    // Mixed radix with the last axis fastest.
    std::size_t rest = i, stride = n;
    for (const Axis& a : spec.axes) {
      stride /= a.values.size();
      const std::size_t k = rest / stride;
      rest %= stride;
      p.labels.push_back(a.labels[k]);
      p.overrides.insert(p.overrides.end(), a.settings[k].begin(), a.settings[k].end());
    }
  }
  return points;
}

Shard ParseShard(const std::string& text) {
  const auto slash = text.find('/');
  auto number = [&](const std::string& s) -> std::optional<std::size_t> {
    if (s.empty() || s.size() > 9 || !std::all_of(s.begin(), s.end(), ::isdigit)) {
      return std::nullopt;
    }
    return static_cast<std::size_t>(std::stoul(s));
  };
  if (slash != std::string::npos) {
    const auto i = number(text.substr(0, slash)), n = number(text.substr(slash + 1));
    if (i && n && *n > 0 && *i < *n) return Shard{*i, *n};
  }
  throw ConfigError(fmt::format(
      "--shard '{}': expected I/N with 0 <= I < N (e.g. 0/4 for the first of four jobs)", text));
}

fs::path PointDirectory(const fs::path& sweep_dir, const Point& p) {
  return sweep_dir / "points" / p.id;
}

namespace {

/// A run folder's JSON file as a mapping. Throws ConfigError naming the file
/// and what is wrong with it (ReadYamlText bounds its size; JSON is YAML).
YAML::Node ReadJsonObject(const fs::path& path) {
  const std::string text = ReadYamlText(path, "a JSON object");
  YAML::Node root;
  if (const auto problem = ParseOneYamlDocument(text, &root)) {
    const YAML::Mark& m = problem->mark;
    throw ConfigError(
        m.is_null() || m.line < 0
            ? fmt::format("{}: {}", path.string(), problem->what)
            : fmt::format("{}:{}:{}: {}", path.string(), m.line + 1, m.column + 1, problem->what));
  }
  if (!root.IsMap()) {
    throw ConfigError(
        fmt::format("{}: expected a JSON object, found {}", path.string(), Kind(root)));
  }
  return root;
}

}  // namespace

PointReading ReadPoint(const fs::path& run_dir) {
  PointReading reading;
  std::error_code ec;
  const fs::path metrics_path = run_dir / "metrics.json", meta_path = run_dir / "metadata.json";
  // metadata.json is written last: without it the run has not finished (or
  // is running now, in another shard).
  if (!fs::exists(meta_path, ec) || !fs::exists(metrics_path, ec)) return reading;
  try {
    const YAML::Node m = ReadJsonObject(metrics_path);
    auto text = [&](std::string_view name) -> std::string {
      const std::string key(name);
      const YAML::Node v = m[key];
      if (!v) throw ConfigError(fmt::format("{}: missing key '{}'", metrics_path.string(), key));
      if (v.IsNull()) return "nan";
      if (!v.IsScalar()) {
        throw ConfigError(fmt::format("{}: {}: expected a number or a string, found {}",
                                      metrics_path.string(), key, Kind(v)));
      }
      return v.Scalar();
    };
    PointResult r;
    r.status = text(MetricKey("status"));
    r.max_abs_velocity_mps = text(MetricKey("max_abs_velocity_mps"));
    r.convergence_time_s = text(MetricKey("convergence_time_s"));
    r.max_abs_velocity_estimate_mps = text(MetricKey("max_abs_velocity_estimate_mps"));
    r.convergence_time_estimate_s = text(MetricKey("convergence_time_estimate_s"));
    // Added later: a sweep folder of older runs still reads, with them empty.
    auto optional_text = [&](std::string_view key) {
      return m[std::string(key)] ? text(key) : std::string();
    };
    r.settling = optional_text(MetricKey("settling"));
    for (std::string_view key : kExtraMetrics) r.extra_metrics.push_back(optional_text(key));
    if (r.status == "interrupted") {
      reading.state = PointReading::State::kInterrupted;
      reading.problem = fmt::format(
          "{}: status 'interrupted' (the run was cut short; its figures cover part of it)",
          metrics_path.string());
      return reading;
    }
    const YAML::Node meta = ReadJsonObject(meta_path);
    const YAML::Node components = meta["components"];
    for (const char* slot : kCostSlots) {
      const YAML::Node c = components && components.IsMap() ? components[slot] : YAML::Node();
      const auto figure = [&](const char* key, std::vector<std::string>* texts, double* total) {
        const YAML::Node v = c && c.IsMap() ? c[key] : YAML::Node();
        const std::string t = v && v.IsScalar() ? v.Scalar() : "nan";
        texts->push_back(t);
        double value = std::nan("");
        try {
          value = std::stod(t);
        } catch (const std::exception&) {
        }
        *total += value;  // NaN propagates: unknown stays unknown
      };
      figure("mass_mg", &r.slot_mass_mg, &r.total_mass_mg);
      figure("power_mW", &r.slot_power_mW, &r.total_power_mW);
    }
    // The other sensors of a `sensors:` run (NAME_sensor, NAME_flow) count in
    // the totals; added after the slots, so a one-sensor run's sums are as before.
    if (components && components.IsMap()) {
      for (const auto& kv : components) {
        const std::string key = kv.first.Scalar();
        if (std::find(std::begin(kCostSlots), std::end(kCostSlots), key) != std::end(kCostSlots)) {
          continue;
        }
        for (const auto& [field, total] :
             {std::pair{"mass_mg", &r.total_mass_mg}, std::pair{"power_mW", &r.total_power_mW}}) {
          const YAML::Node v = kv.second.IsMap() ? kv.second[field] : YAML::Node();
          double value = std::nan("");
          try {
            if (v && v.IsScalar()) value = std::stod(v.Scalar());
          } catch (const std::exception&) {
          }
          *total += value;
        }
      }
    }
    reading.state = PointReading::State::kDone;
    reading.result = std::move(r);
  } catch (const ConfigError& e) {
    // Removed since the check (its shard is running it again): not run, not damaged.
    if (!fs::exists(meta_path, ec) || !fs::exists(metrics_path, ec)) return PointReading{};
    reading.state = PointReading::State::kDamaged;
    reading.problem = e.what();
  }
  return reading;
}

std::optional<PointResult> ReadPointResult(const fs::path& run_dir) {
  return ReadPoint(run_dir).result;
}

namespace {

/// A field holding a comma, a quote or a line break is quoted, RFC 4180 style.
std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) {
    q.push_back(c);
    if (c == '"') q.push_back('"');
  }
  q.push_back('"');
  return q;
}

/// One point's row of summary.csv (and pareto.csv).
std::string Row(const Point& p, const std::optional<PointResult>& result,
                const std::string& no_result) {
  std::string out = p.id;
  for (const auto& label : p.labels) {
    out.push_back(',');
    out += CsvField(label);
  }
  if (!result) {
    // Empty metric (4 + settling + extras), total (2) and per-slot (2 each) cells.
    constexpr std::size_t kEmptyCells =
        4 + 1 + std::size(kExtraMetrics) + 2 + 2 * std::size(kCostSlots);
    return out + "," + CsvField(no_result) + std::string(kEmptyCells, ',') + "\n";
  }
  const PointResult& r = *result;
  out += fmt::format(",{},{},{},{},{},{}", CsvField(r.status), r.max_abs_velocity_mps,
                     r.convergence_time_s, r.max_abs_velocity_estimate_mps,
                     r.convergence_time_estimate_s, CsvField(r.settling));
  for (std::size_t k = 0; k < std::size(kExtraMetrics); ++k) {
    out += "," + (k < r.extra_metrics.size() ? r.extra_metrics[k] : std::string());
  }
  out += fmt::format(",{},{}", r.total_mass_mg, r.total_power_mW);
  for (std::size_t k = 0; k < r.slot_mass_mg.size(); ++k) {
    out += fmt::format(",{},{}", r.slot_mass_mg[k], r.slot_power_mW[k]);
  }
  return out + "\n";
}

/// summary.csv's (and pareto.csv's) header line.
std::string Header(const SweepSpec& spec) {
  std::string out = "point";
  for (const auto& a : spec.axes) {
    out.push_back(',');
    out += CsvField(a.key);
  }
  out +=
      ",status,max_abs_velocity_mps,convergence_time_s,max_abs_velocity_estimate_mps,"
      "convergence_time_estimate_s,settling";
  for (std::string_view key : kExtraMetrics) out += fmt::format(",{}", key);
  out += ",total_mass_mg,total_power_mW";
  for (const char* slot : kCostSlots) out += fmt::format(",{0}_mass_mg,{0}_power_mW", slot);
  return out + '\n';
}

}  // namespace

std::string SummaryCsv(const SweepSpec& spec, const std::vector<Point>& points,
                       const std::vector<std::optional<PointResult>>& results,
                       const std::vector<std::string>& no_result) {
  std::string out = Header(spec);
  for (std::size_t i = 0; i < points.size(); ++i) out += Row(points[i], results[i], no_result[i]);
  return out;
}

std::vector<bool> ParetoFront(const std::vector<std::vector<double>>& objectives) {
  // If b dominates a, b is no greater anywhere and smaller somewhere, so b
  // comes first in lexicographic order: scanning in that order, a point need
  // only be compared with the front found so far.
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < objectives.size(); ++i) {
    const auto& o = objectives[i];
    if (std::all_of(o.begin(), o.end(), [](double v) { return std::isfinite(v); })) {
      order.push_back(i);
    }
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return objectives[a] < objectives[b]; });
  std::vector<bool> on_front(objectives.size(), false);
  std::vector<std::size_t> front;
  for (const std::size_t i : order) {
    const auto& a = objectives[i];
    const bool dominated = std::any_of(front.begin(), front.end(), [&](std::size_t j) {
      const auto& b = objectives[j];
      bool strictly = false;
      for (std::size_t k = 0; k < a.size(); ++k) {
        if (b[k] > a[k]) return false;
        strictly = strictly || b[k] < a[k];
      }
      return strictly;
    });
    if (!dominated) {
      front.push_back(i);
      on_front[i] = true;
    }
  }
  return on_front;
}

std::string ParetoCsv(const SweepSpec& spec, const std::vector<Point>& points,
                      const std::vector<std::optional<PointResult>>& results) {
  std::vector<std::vector<double>> objectives(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& r = results[i];
    const auto number = [](const std::string& t) {
      try {
        return std::stod(t);
      } catch (const std::exception&) {
        return std::nan("");
      }
    };
    if (r && r->status == "completed") {
      objectives[i] = {number(r->max_abs_velocity_mps), number(r->convergence_time_s),
                       r->total_power_mW, r->total_mass_mg};
    } else {
      objectives[i] = {std::nan("")};
    }
  }
  const std::vector<bool> front = ParetoFront(objectives);
  std::string out = Header(spec);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (front[i]) out += Row(points[i], results[i], "not_run");
  }
  return out;
}

double EstimatedWork(const RunConfig& config, const CameraSpec& camera) {
  const double ticks = config.run.GetDouble("duration_s") * config.run.GetDouble("loop_rate_hz");
  // Per-tick costs on llvmpipe (docs/performance.md): a rendered sample about
  // 10 ns, the flow about 13 ns per output pixel (LK; II is less), and about
  // 70 us of everything else (plant, control, record, the render's fixed part).
  constexpr double kSampleNs = 10, kFlowPixelNs = 13, kFixedNs = 70'000;
  const double width = camera.width_px, height = camera.height_px;
  const double supersample = camera.supersample;
  const double samples = width * height * supersample * supersample;
  return ticks * (kSampleNs * samples + kFlowPixelNs * width * height + kFixedNs);
}

std::vector<std::size_t> LongestFirst(const std::vector<double>& work) {
  std::vector<std::size_t> order(work.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&work](std::size_t a, std::size_t b) { return work[a] > work[b]; });
  return order;
}

}  // namespace beeloop::sweep
