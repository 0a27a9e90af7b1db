#pragma once
/// Bounds on a parsed YAML document, checked before anything walks it: an
/// alias can make a node its own child (`&a [*a]`: infinite depth) or make a
/// few lines expand to billions of nodes (aliases of aliases). yaml-cpp
/// builds such graphs without complaint; every recursive walk over them then
/// overflows the stack or never ends. Header-only (needs yaml-cpp), so that
/// every part that parses YAML (configs, sweeps, scenes) applies the same rule.
///
/// ParseOneYamlDocument is the whole entry point: besides the bounds, it
/// refuses what yaml-cpp's Load would drop without a word (a second document
/// after `---`, a tag such as `!foo` that nothing reads) and finds deep nesting
/// before yaml-cpp's own recursion limit, whose message is only "bad file".

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace beeloop {

/// Deeper than any configuration needs (ours nest 3 levels).
inline constexpr std::size_t kMaxYamlDepth = 64;
/// More nodes than any configuration, sweep or scene holds, counted with
/// aliases expanded.
inline constexpr std::size_t kMaxYamlNodes = 1000000;

/// What is wrong with a YAML text, and where (a null mark when unknown). The
/// message says what was expected and found, for the caller to prefix with
/// the file (and the mark as line:column) or the option.
struct YamlProblem {
  YAML::Mark mark = YAML::Mark::null_mark();
  std::string what;
};

namespace yaml_detail {

inline std::optional<YamlProblem> BoundsProblem(const YAML::Node& root) {
  struct Entry {
    YAML::Node node;
    std::size_t depth;
  };
  std::vector<Entry> stack{{root, 1}};
  std::size_t visited = 0;
  while (!stack.empty()) {
    Entry e = std::move(stack.back());
    stack.pop_back();
    if (++visited > kMaxYamlNodes) {
      return YamlProblem{YAML::Mark::null_mark(),
                         "expected at most " + std::to_string(kMaxYamlNodes) +
                             " nodes with aliases expanded, found more (aliases of aliases?)"};
    }
    if (e.depth > kMaxYamlDepth) {
      const YAML::Mark m = e.node.Mark();
      return YamlProblem{
          m, "expected nesting at most " + std::to_string(kMaxYamlDepth) +
                 " levels deep, found deeper" +
                 (m.line >= 0 ? " at line " + std::to_string(m.line + 1) : std::string()) +
                 " (a self-referencing alias such as '&a [*a]'?)"};
    }
    if (e.node.IsSequence()) {
      for (const auto& item : e.node) stack.push_back({item, e.depth + 1});
    } else if (e.node.IsMap()) {
      for (const auto& kv : e.node) {
        stack.push_back({kv.first, e.depth + 1});
        stack.push_back({kv.second, e.depth + 1});
      }
    }
  }
  return std::nullopt;
}

/// Tags a document may carry: none ("?" plain, "!" quoted) or YAML's core
/// schema ones. Anything else (`!foo`, `!!binary`) names a type nothing here
/// constructs, so its data would be read as if the tag were not there.
inline bool KnownTag(const std::string& tag) {
  if (tag.empty() || tag == "?" || tag == "!") return true;
  static const char* const kCore[] = {"str", "int", "float", "bool", "null", "seq", "map"};
  for (const char* t : kCore) {
    if (tag == std::string("tag:yaml.org,2002:") + t) return true;
  }
  return false;
}

/// Walks the parser's events (no nodes built): counts documents, checks tags
/// and the nesting depth as written, each with the mark of the node at fault.
class Checker : public YAML::EventHandler {
 public:
  struct Stop {
    YamlProblem problem;
  };
  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents_ > 1) {
      throw Stop{{mark,
                  "expected one YAML document, found a second one ('---' starts another; "
                  "everything after it would be ignored)"}};
    }
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t,
                const std::string&) override {
    CheckTag(mark, tag);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    Open(mark, tag);
  }
  void OnSequenceEnd() override { --depth_; }
  void OnMapStart(const YAML::Mark& mark, const std::string& tag, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    Open(mark, tag);
  }
  void OnMapEnd() override { --depth_; }

 private:
  void CheckTag(const YAML::Mark& mark, const std::string& tag) {
    if (KnownTag(tag)) return;
    throw Stop{{mark,
                "expected no tag or a standard one (!!str, !!int, !!float, !!bool, !!null, "
                "!!seq, !!map), found the tag '" +
                    tag + "'"}};
  }
  void Open(const YAML::Mark& mark, const std::string& tag) {
    CheckTag(mark, tag);
    // The collection's elements sit one level deeper, as BoundsProblem counts them.
    if (++depth_ + 1 > kMaxYamlDepth) {
      throw Stop{{mark, "expected nesting at most " + std::to_string(kMaxYamlDepth) +
                            " levels deep, found deeper here"}};
    }
  }
  std::size_t documents_ = 0;
  std::size_t depth_ = 0;
};

}  // namespace yaml_detail

/// What is wrong with `root`'s shape, or nullopt. The message says what was
/// expected and found, for the caller to prefix with the file or option.
[[nodiscard]] inline std::optional<std::string> YamlBoundsProblem(const YAML::Node& root) {
  if (auto p = yaml_detail::BoundsProblem(root)) return p->what;
  return std::nullopt;
}

/// Parses `text` as exactly one YAML document into `*out`: a syntax error, a
/// second document, an unknown tag, nesting deeper than kMaxYamlDepth or more
/// than kMaxYamlNodes nodes with aliases expanded is returned as a problem
/// (with the mark where it is, when known) and `*out` is left alone. An empty
/// text is one null document.
[[nodiscard]] inline std::optional<YamlProblem> ParseOneYamlDocument(const std::string& text,
                                                                     YAML::Node* out) {
  try {
    // First the events alone: they stop at the first problem, before
    // yaml-cpp's own recursion limit and before any node is built.
    std::istringstream in(text);
    YAML::Parser parser(in);
    yaml_detail::Checker checker;
    while (parser.HandleNextDocument(checker)) {
    }
    YAML::Node root = YAML::Load(text);
    if (auto p = yaml_detail::BoundsProblem(root)) return p;
    *out = root;
    return std::nullopt;
  } catch (const yaml_detail::Checker::Stop& stop) {
    return stop.problem;
  } catch (const YAML::ParserException& e) {
    return YamlProblem{e.mark, "YAML syntax error: " + e.msg};
  } catch (const YAML::Exception& e) {
    return YamlProblem{e.mark, "YAML error: " + e.msg};
  }
}

}  // namespace beeloop
