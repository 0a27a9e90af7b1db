#pragma once
/// The generated text of the two recorded tables, timeseries.csv's columns
/// (kTimeSeriesColumns) and metrics.json's keys (kRunMetrics): their Markdown
/// tables in docs/recording.md and their Python name modules. Both tables'
/// rows have a name, a meaning and who writes them (six_dof_only,
/// hardware_only); `name` picks the row's name field.

#include <fmt/format.h>

#include <string>
#include <string_view>

namespace beeloop::detail {

/// Who writes a row: every run, 6-DOF plants only, or runs with a hardware plugin only.
template <typename Row>
[[nodiscard]] const char* WrittenBy(const Row& row) {
  return row.six_dof_only ? "6-DOF plants" : row.hardware_only ? "hardware runs" : "every run";
}

/// "| `name` | meaning | written by |" for every row, under a header whose
/// first column is `first`.
template <typename Rows, typename Name>
[[nodiscard]] std::string TableMarkdown(std::string_view first, const Rows& rows, Name name) {
  std::string md = fmt::format("| {} | meaning | written by |\n|---|---|---|\n", first);
  for (const auto& row : rows) {
    md += fmt::format("| `{}` | {} | {} |\n", name(row), row.meaning, WrittenBy(row));
  }
  return md;
}

/// One `    name = "name"  # meaning` class attribute per row.
template <typename Rows, typename Name>
[[nodiscard]] std::string PythonAttributes(const Rows& rows, Name name) {
  std::string py;
  for (const auto& row : rows)
    py += fmt::format("    {0} = \"{0}\"  # {1}\n", name(row), row.meaning);
  return py;
}

/// The `    "name",` lines of a tuple, for the rows `keep` selects.
template <typename Rows, typename Name, typename Keep>
[[nodiscard]] std::string PythonTupleItems(const Rows& rows, Name name, Keep keep) {
  std::string py;
  for (const auto& row : rows) {
    if (keep(row)) py += fmt::format("    \"{}\",\n", name(row));
  }
  return py;
}

/// The selections of PythonTupleItems: each row lands in exactly one.
inline constexpr auto kEveryRun = [](const auto& row) {
  return !row.six_dof_only && !row.hardware_only;
};
inline constexpr auto kSixDofOnly = [](const auto& row) { return row.six_dof_only; };
inline constexpr auto kHardwareOnly = [](const auto& row) { return row.hardware_only; };

}  // namespace beeloop::detail
