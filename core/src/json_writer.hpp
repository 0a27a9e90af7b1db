#pragma once
// Internal to beeloop_core: not installed, not part of the public API.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace beeloop::detail {

/// A JsonWriter call that would make the document invalid JSON (a value without a key inside
/// an object, an unbalanced End..., a second top-level value...). A bug in the caller, never a
/// user error: the message names the call and what the writer expected instead.
class JsonWriterError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

/// Streaming writer for the run records (metrics.json, metadata.json). It tracks the nesting,
/// so commas, colons, braces and indentation come out right by construction, and it throws
/// JsonWriterError on misuse instead of writing bad JSON. Output is deterministic: the same calls
/// give the same bytes.
///
///   JsonWriter w;
///   w.BeginObject().Key("status").String("completed").Key("t_s").Number(2.5).EndObject();
///   std::string text = w.Finish();  // "{\n  \"status\": \"completed\",\n  \"t_s\": 2.5\n}\n"
class JsonWriter final {
 public:
  /// kMultiline: one member per line, indented two spaces per level. kSingleLine: the whole
  /// container on one line (`[1, 2, 3]`, `{"a": 1, "b": 2}`); everything nested inside it is
  /// single-line too.
  enum class Layout { kMultiline, kSingleLine };

  JsonWriter& BeginObject(Layout layout = Layout::kMultiline);
  JsonWriter& EndObject();
  /// Arrays default to one line: the records hold short lists of numbers and small matrices.
  JsonWriter& BeginArray(Layout layout = Layout::kSingleLine);
  JsonWriter& EndArray();

  /// The name of the next member; only directly inside an object, and only once per value.
  JsonWriter& Key(std::string_view key);

  /// A string; `"`, `\` and control characters are escaped (\n, \t, else \u00XX). Other bytes,
  /// UTF-8 included, are copied as they are.
  JsonWriter& String(std::string_view value);
  /// A finite double in the shortest text that reads back to the same value (fmt "{}", as in
  /// timeseries.csv); NaN and +-inf, which JSON cannot spell, become null.
  JsonWriter& Number(double value);
  JsonWriter& Integer(std::int64_t value);
  JsonWriter& Bool(bool value);
  JsonWriter& Null();

  /// The document followed by a newline. Throws JsonWriterError unless exactly one top-level
  /// value was written and every object and array is closed.
  [[nodiscard]] std::string Finish() const;

 private:
  struct Frame {
    bool object = false;
    Layout layout = Layout::kMultiline;
    int members = 0;              ///< values (arrays) or keys (objects) written so far
    bool awaiting_value = false;  ///< objects: Key() was called and its value is still due
    std::string key;              ///< objects: the latest key, for error messages
  };

  /// Writes the separator and indentation that precede a value; `what` names the call.
  void BeforeValue(const char* what);
  void Begin(bool object, Layout layout, const char* what);
  void End(bool object, const char* what);
  void NewlineAndIndent(std::size_t depth);
  /// Where the writer is, for error messages: "at components.sensor[2]", "at the top level".
  [[nodiscard]] std::string Where() const;
  [[noreturn]] void Fail(const char* what, std::string_view expected) const;

  std::string out_;
  std::vector<Frame> stack_;
  bool complete_ = false;  ///< the top-level value has been written
};

/// `value` as a JSON string literal, quotes included (the escaping JsonWriter::String uses).
[[nodiscard]] std::string JsonQuote(std::string_view value);

}  // namespace beeloop::detail
