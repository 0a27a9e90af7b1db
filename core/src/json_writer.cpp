#include "json_writer.hpp"

#include <fmt/format.h>

#include <cmath>

namespace beeloop::detail {

std::string JsonQuote(std::string_view value) {
  std::string out;
  out.reserve(value.size() + 2);
  out += '"';
  for (const char c : value) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          out += fmt::format("\\u{:04x}", static_cast<unsigned>(static_cast<unsigned char>(c)));
        } else {
          out += c;
        }
    }
  }
  out += '"';
  return out;
}

JsonWriter& JsonWriter::BeginObject(Layout layout) {
  Begin(true, layout, "BeginObject()");
  return *this;
}

JsonWriter& JsonWriter::EndObject() {
  End(true, "EndObject()");
  return *this;
}

JsonWriter& JsonWriter::BeginArray(Layout layout) {
  Begin(false, layout, "BeginArray()");
  return *this;
}

JsonWriter& JsonWriter::EndArray() {
  End(false, "EndArray()");
  return *this;
}

JsonWriter& JsonWriter::Key(std::string_view key) {
  if (stack_.empty() || !stack_.back().object)
    Fail("Key()", "a value, not a key, outside an object");
  Frame& f = stack_.back();
  if (f.awaiting_value) Fail("Key()", fmt::format("a value for key {}", JsonQuote(f.key)));
  if (f.members > 0) out_ += ',';
  if (f.layout == Layout::kMultiline) {
    NewlineAndIndent(stack_.size());
  } else if (f.members > 0) {
    out_ += ' ';
  }
  out_ += JsonQuote(key);
  out_ += ": ";
  ++f.members;
  f.awaiting_value = true;
  f.key = std::string(key);
  return *this;
}

JsonWriter& JsonWriter::String(std::string_view value) {
  BeforeValue("String()");
  out_ += JsonQuote(value);
  return *this;
}

JsonWriter& JsonWriter::Number(double value) {
  BeforeValue("Number()");
  out_ += std::isfinite(value) ? fmt::format("{}", value) : "null";
  return *this;
}

JsonWriter& JsonWriter::Integer(std::int64_t value) {
  BeforeValue("Integer()");
  out_ += fmt::format("{}", value);
  return *this;
}

JsonWriter& JsonWriter::Bool(bool value) {
  BeforeValue("Bool()");
  out_ += value ? "true" : "false";
  return *this;
}

JsonWriter& JsonWriter::Null() {
  BeforeValue("Null()");
  out_ += "null";
  return *this;
}

std::string JsonWriter::Finish() const {
  if (!stack_.empty()) {
    Fail("Finish()", stack_.back().object ? "EndObject() first" : "EndArray() first");
  }
  if (!complete_) Fail("Finish()", "a top-level value first");
  return out_ + '\n';
}

void JsonWriter::BeforeValue(const char* what) {
  if (stack_.empty()) {
    if (complete_) Fail(what, "nothing more: the document already holds its one top-level value");
    complete_ = true;  // a container still open here is caught by Finish()
    return;
  }
  Frame& f = stack_.back();
  if (f.object) {
    if (!f.awaiting_value) Fail(what, "Key() first: every value inside an object needs a key");
    f.awaiting_value = false;
    return;
  }
  if (f.members > 0) out_ += ',';
  if (f.layout == Layout::kMultiline) {
    NewlineAndIndent(stack_.size());
  } else if (f.members > 0) {
    out_ += ' ';
  }
  ++f.members;
}

void JsonWriter::Begin(bool object, Layout layout, const char* what) {
  BeforeValue(what);
  // A single-line container keeps everything inside it on its line.
  if (!stack_.empty() && stack_.back().layout == Layout::kSingleLine) layout = Layout::kSingleLine;
  Frame frame;
  frame.object = object;
  frame.layout = layout;
  stack_.push_back(std::move(frame));
  out_ += object ? '{' : '[';
}

void JsonWriter::End(bool object, const char* what) {
  if (stack_.empty()) Fail(what, object ? "an open object to close" : "an open array to close");
  const Frame& f = stack_.back();
  if (f.object != object) Fail(what, f.object ? "EndObject()" : "EndArray()");
  if (f.awaiting_value) Fail(what, fmt::format("a value for key {}", JsonQuote(f.key)));
  const bool multiline_with_members = f.layout == Layout::kMultiline && f.members > 0;
  stack_.pop_back();
  if (multiline_with_members) NewlineAndIndent(stack_.size());
  out_ += object ? '}' : ']';
}

void JsonWriter::NewlineAndIndent(std::size_t depth) {
  out_ += '\n';
  out_.append(2 * depth, ' ');
}

std::string JsonWriter::Where() const {
  if (stack_.empty()) return "at the top level";
  // JSONPath of the innermost open container: keys and indices of the values that hold it.
  std::string path = "$";
  for (std::size_t i = 0; i + 1 < stack_.size(); ++i) {
    const Frame& f = stack_[i];
    path += f.object ? "." + f.key : fmt::format("[{}]", f.members - 1);
  }
  const Frame& inner = stack_.back();
  std::string where = fmt::format("in the {} at {}", inner.object ? "object" : "array", path);
  if (inner.object && inner.members > 0)
    where += fmt::format(" (latest key {})", JsonQuote(inner.key));
  return where;
}

void JsonWriter::Fail(const char* what, std::string_view expected) const {
  throw JsonWriterError(fmt::format("JsonWriter: {} {}; expected {}", what, Where(), expected));
}

}  // namespace beeloop::detail
