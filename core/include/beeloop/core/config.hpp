#pragma once
/// The run configuration: one YAML file that picks a plugin per slot, gives
/// its parameters, and sets the run's own settings.
///
///   run:
///     duration_s: 120
///     loop_rate_hz: 100
///     ...
///   environment: {plugin: meadow, ...parameters...}
///   sensor:      {plugin: virtual_firefly, resolution_px: 64, fov_deg: 90}
///   flow:        {plugin: lucas_kanade}
///
/// or, for several sensors on one body, in place of `sensor:` and `flow:`:
///
///   sensors:
///     - {name: frontal, plugin: virtual_firefly, flow: {plugin: lucas_kanade}}
///     - {name: ventral, plugin: virtual_firefly, mount_rpy_deg: [0, 90, 0],
///        frame_rate_hz: 50, flow: {plugin: image_interpolation}}
///
/// Overrides reach an entry as `sensors.NAME.KEY=VALUE` (its flow's as
/// `sensors.NAME.flow.KEY=VALUE`).
///   controller:  {plugin: hover_controller, design: pole_placement}
///   plant:       {plugin: planar_body}
///
/// Parsing is strict: unknown keys, missing required keys, wrong types and
/// out-of-range values raise ConfigError naming file:line:column, the key,
/// what was expected and what was found.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "beeloop/core/parameters.hpp"
#include "beeloop/core/plugin_loader.hpp"

namespace beeloop {

/// One slot: which plugin, and its validated parameters.
struct SlotConfig {
  std::string plugin;
  ParameterSet params;
  /// The loader's ClassInfo, or `own_info`'s for a class that declares more
  /// parameters from its string ones (abi::ClassParamsHook: a Python class).
  const ClassInfo* info = nullptr;
  std::shared_ptr<const ClassInfo> own_info;  ///< the loader's, with those parameters added
};

/// One entry of `sensors:` after the first: its own sensor plugin and the
/// flow plugin that reads it (the first entry's fill the `sensor` and `flow`
/// slots, as the one-sensor form does).
struct SensorChannelConfig {
  std::string name;       ///< the entry's `name`: its columns' and metadata's prefix
  int frame_divisor = 1;  ///< a frame every N loop ticks (loop_rate_hz / frame_rate_hz)
  SlotConfig sensor;
  SlotConfig flow;
};

struct RunConfig {
  std::filesystem::path source;             ///< the YAML file it was read from
  ParameterSet run;                         ///< validated `run:` settings (RunSettingsSchema)
  std::map<std::string, SlotConfig> slots;  ///< keyed by slot name
  std::vector<std::string> overrides;       ///< the --set arguments, as given
  /// `run.plugin_path`: plugin folders searched before BEELOOP_PLUGIN_PATH,
  /// absolute (relative entries are resolved against the config file's
  /// folder), so that a run folder's config.yaml finds the same plugins.
  std::vector<std::filesystem::path> plugin_path;
  /// `sensors:` (several sensors on one body): the first entry's name, empty
  /// with the one-sensor `sensor:` and `flow:` form.
  std::string first_sensor_name;
  /// The entries after the first, in the file's order.
  std::vector<SensorChannelConfig> extra_sensors;
};

/// The `run:` section's declared settings (same declaration form as plugin parameters).
[[nodiscard]] const std::vector<ParamInfo>& RunSettingsSchema();

/// Load and validate a configuration. `overrides` are `section.key=value`
/// strings (values are YAML scalars or flow sequences). An empty or null value
/// (`run.duration_s=`, `=~`, `=null`) is an error, not the default; an empty
/// string is written `key=""`. Throws ConfigError.
///
/// `on_plugin_change` says what an override `SLOT.plugin=NAME` naming another
/// plugin than the file's does to the file's other keys of that slot: kept
/// (`beeloop run`, sweeps: the base file's keys are meant for every variant)
/// or dropped (`beeloop replay`: a recorded run's config.yaml lists every
/// parameter of the plugin it ran, which the new plugin would not know).
enum class OnPluginChange { kKeepParameters, kDropParameters };
[[nodiscard]] RunConfig LoadRunConfig(
    const std::filesystem::path& path, const std::vector<std::string>& overrides,
    PluginLoader& loader, OnPluginChange on_plugin_change = OnPluginChange::kKeepParameters);

/// Validate the mapping `section` of a YAML text against one class's
/// parameters (used by tools that load a single plugin). Throws ConfigError.
[[nodiscard]] ParameterSet ValidateSlotParameters(const std::string& yaml_text,
                                                  const std::string& section,
                                                  const ClassInfo& info);

/// Checks `KEY=VALUE` strings (a CLI option such as `--param`, named `option` in
/// errors) against a class's parameters. Each VALUE is parsed as one YAML value,
/// as `--set` does.
[[nodiscard]] ParameterSet ValidateKeyValueParameters(const std::vector<std::string>& key_values,
                                                      const std::string& option,
                                                      const ClassInfo& info);

/// The text of a YAML file, checked before any parsing: it exists, is a regular
/// file, is not empty (`expected` says what it should hold, for the message),
/// is not over the configuration size limit and holds no binary bytes (named
/// file:line:column). For tools with YAML files of their own (sweep files).
/// Throws ConfigError.
[[nodiscard]] std::string ReadYamlText(const std::filesystem::path& path,
                                       const std::string& expected);

/// The fully resolved configuration (every default filled in) as YAML text.
/// Loading it again gives the same run, whatever the strings hold: every
/// string value is a double-quoted scalar (YamlDoubleQuoted), and the source
/// path and --set arguments in its comments are quoted the same way, so a
/// line break in them cannot end a comment.
[[nodiscard]] std::string ResolvedConfigYaml(const RunConfig& config);

/// `text` as a YAML double-quoted scalar that reads back as the same bytes:
/// `"` and `\` escaped, control characters, line breaks (also U+0085, U+2028,
/// U+2029), the byte-order mark and non-characters as \n, \t, \xNN or
/// \uNNNN; other UTF-8 as is. Bytes that are not UTF-8 are kept as they are
/// (no YAML escape stands for them; yaml-cpp reads them back unchanged).
[[nodiscard]] std::string YamlDoubleQuoted(const std::string& text);

/// `text` as error messages echo it: control characters escaped (a line break
/// would split the message) and, past 80 bytes, cut with "... (N bytes)".
[[nodiscard]] std::string EchoText(const std::string& text);

/// Markdown reference of the run settings and every plugin's parameters.
[[nodiscard]] std::string ConfigurationReferenceMarkdown(PluginLoader& loader);

/// Human-readable description of one class's parameters (`plugins --describe`).
[[nodiscard]] std::string DescribeClass(const ClassInfo& info);

}  // namespace beeloop
