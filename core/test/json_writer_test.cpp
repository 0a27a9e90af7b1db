#include "json_writer.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace beeloop::detail {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;
using Layout = JsonWriter::Layout;

// yaml-cpp is the independent reader: JSON is YAML flow syntax, and its double-quoted scalars
// take the same escapes (\" \\ \n \t \uXXXX).
YAML::Node Parse(const std::string& json) { return YAML::Load(json); }

std::string Document(const std::string& value) {
  JsonWriter w;
  w.String(value);
  return w.Finish();
}

TEST(JsonWriterTest, EscapesQuotesBackslashesAndControlCharacters) {
  EXPECT_EQ(JsonQuote("plain"), "\"plain\"");
  EXPECT_EQ(JsonQuote("say \"hi\""), R"("say \"hi\"")");
  EXPECT_EQ(JsonQuote("C:\\runs\\a"), R"("C:\\runs\\a")");
  EXPECT_EQ(JsonQuote("a\nb\tc"), R"("a\nb\tc")");
  EXPECT_EQ(JsonQuote("\x01\x1f\r\b\x7f"), "\"\\u0001\\u001f\\u000d\\u0008\x7f\"");
  EXPECT_EQ(JsonQuote(std::string("a\0b", 3)), R"("a\u0000b")");
  EXPECT_EQ(JsonQuote("\xc2\xb5m"), "\"\xc2\xb5m\"");  // UTF-8 ("µm") is copied as is
  EXPECT_EQ(JsonQuote(""), "\"\"");
  // The writer's String uses the same escaping.
  EXPECT_EQ(Document("x\"y"), "\"x\\\"y\"\n");
}

TEST(JsonWriterTest, EscapedStringsReadBackUnchanged) {
  const std::vector<std::string> strings = {
      "",
      "plain",
      "say \"hi\"",
      "C:\\runs\\a\\",
      "a\nb\tc",
      "\x01",
      "\x1f\r\b\f\x7f",
      "\xc2\xb5m \xe2\x80\x94",
      "\\u0041 is not A",
      "{\"k\": [1, 2]}",
  };
  for (const std::string& s : strings) {
    JsonWriter w;
    w.BeginObject().Key(s).String(s).EndObject();
    const std::string json = w.Finish();
    const YAML::Node node = Parse(json);
    ASSERT_TRUE(node.IsMap()) << json;
    ASSERT_EQ(node.size(), 1u) << json;
    EXPECT_EQ(node.begin()->first.as<std::string>(), s) << json;
    EXPECT_EQ(node.begin()->second.as<std::string>(), s) << json;
  }
}

TEST(JsonWriterTest, PrettyPrintsNestedContainersWithTwoSpaceIndentation) {
  JsonWriter w;
  w.BeginObject();
  w.Key("status").String("completed");
  w.Key("seed").Integer(42);
  w.Key("gain").BeginObject(Layout::kSingleLine);
  w.Key("lateral").Number(-17.5).Key("source").String("configuration");
  w.EndObject();
  w.Key("components").BeginObject();
  w.Key("controller").BeginObject();
  w.Key("poles").BeginArray().Number(-1).Number(-2.5).Number(-3).EndArray();
  w.Key("K").BeginArray();
  w.BeginArray().Number(1).Number(2).EndArray();
  w.BeginArray().Number(3).Number(4).EndArray();
  w.EndArray();
  w.Key("details").BeginObject().EndObject();
  w.Key("empty").BeginArray().EndArray();
  w.EndObject();
  w.EndObject();
  w.Key("list").BeginArray(Layout::kMultiline).Bool(true).Null().BeginObject().EndObject();
  w.EndArray();
  w.Key("ok").Bool(false);
  w.EndObject();
  EXPECT_EQ(w.Finish(), R"({
  "status": "completed",
  "seed": 42,
  "gain": {"lateral": -17.5, "source": "configuration"},
  "components": {
    "controller": {
      "poles": [-1, -2.5, -3],
      "K": [[1, 2], [3, 4]],
      "details": {},
      "empty": []
    }
  },
  "list": [
    true,
    null,
    {}
  ],
  "ok": false
}
)");
}

TEST(JsonWriterTest, SingleLineContainersKeepTheirContentsOnOneLine) {
  JsonWriter w;
  w.BeginObject(Layout::kSingleLine);
  w.Key("a").BeginObject(Layout::kMultiline).Key("b").BeginArray(Layout::kMultiline);
  w.Number(1).Number(2).EndArray().EndObject().Key("c").Null();
  w.EndObject();
  EXPECT_EQ(w.Finish(), "{\"a\": {\"b\": [1, 2]}, \"c\": null}\n");
}

TEST(JsonWriterTest, NumbersUseTheShortestTextThatReadsBackExactly) {
  const auto text = [](double v) {
    JsonWriter w;
    w.Number(v);
    return w.Finish();
  };
  EXPECT_EQ(text(2.0), "2\n");
  EXPECT_EQ(text(0.1), "0.1\n");
  EXPECT_EQ(text(-0.02), "-0.02\n");
  EXPECT_EQ(text(1.0 / 3.0), "0.3333333333333333\n");
  EXPECT_EQ(text(1e21), "1e+21\n");
  EXPECT_EQ(text(1.5e-7), "1.5e-07\n");
  const auto integer = [](std::int64_t v) {
    JsonWriter w;
    w.Integer(v);
    return w.Finish();
  };
  EXPECT_EQ(integer(0), "0\n");
  EXPECT_EQ(integer(std::numeric_limits<std::int64_t>::min()), "-9223372036854775808\n");

  // Every finite value reads back to the same double through an independent parser.
  const std::vector<double> values = {0.0,
                                      1.0,
                                      -1.0,
                                      0.1,
                                      1.0 / 3.0,
                                      -2.0 / 7.0,
                                      6.02214076e23,
                                      1.602176634e-19,
                                      123456789012345678.0,
                                      std::numeric_limits<double>::max(),
                                      std::numeric_limits<double>::lowest(),
                                      std::numeric_limits<double>::min(),
                                      std::numeric_limits<double>::epsilon(),
                                      std::nextafter(1.0, 2.0)};
  JsonWriter w;
  w.BeginArray();
  for (double v : values) w.Number(v);
  w.EndArray();
  const std::string json = w.Finish();
  const YAML::Node node = Parse(json);
  ASSERT_TRUE(node.IsSequence()) << json;
  ASSERT_EQ(node.size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    EXPECT_EQ(node[i].as<double>(), values[i]) << i << ": " << json;
  }
}

TEST(JsonWriterTest, NonFiniteNumbersBecomeNull) {
  JsonWriter w;
  w.BeginArray();
  w.Number(std::numeric_limits<double>::quiet_NaN());
  w.Number(std::numeric_limits<double>::infinity());
  w.Number(-std::numeric_limits<double>::infinity());
  w.Number(1.5);
  w.EndArray();
  const std::string json = w.Finish();
  EXPECT_EQ(json, "[null, null, null, 1.5]\n");
  const YAML::Node node = Parse(json);
  ASSERT_EQ(node.size(), 4u);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(node[i].IsNull()) << i;
  EXPECT_EQ(node[3].as<double>(), 1.5);
}

TEST(JsonWriterTest, RecordShapedDocumentRoundTrips) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  JsonWriter w;
  w.BeginObject();
  w.Key("beeloop_version").String("0.1.0");
  w.Key("host").String("bench \"2\"");
  w.Key("seed").Integer(-7);
  w.Key("flow_gain").Null();
  w.Key("timing").BeginObject();
  w.Key("ticks").Integer(100).Key("lateness_mean_s").Number(2.5e-5);
  w.EndObject();
  w.Key("failure").String("");
  w.Key("components").BeginObject();
  w.Key("controller").BeginObject();
  w.Key("mass_mg").Number(nan).Key("power_mW").Number(12.25).Key("details").BeginObject();
  w.Key("A").BeginArray();
  w.BeginArray().Number(0).Number(1).EndArray();
  w.BeginArray().Number(-0.5).Number(nan).EndArray();
  w.EndArray();
  w.Key("renderer").String("EGL\tsoftware");
  w.EndObject().EndObject().EndObject();
  w.Key("real_time").Bool(true);
  w.EndObject();
  const std::string json = w.Finish();

  const YAML::Node doc = Parse(json);
  ASSERT_TRUE(doc.IsMap()) << json;
  EXPECT_EQ(doc.size(), 8u);
  EXPECT_EQ(doc["beeloop_version"].as<std::string>(), "0.1.0");
  EXPECT_EQ(doc["host"].as<std::string>(), "bench \"2\"");
  EXPECT_EQ(doc["seed"].as<int>(), -7);
  EXPECT_TRUE(doc["flow_gain"].IsNull());
  EXPECT_EQ(doc["timing"]["ticks"].as<std::int64_t>(), 100);
  EXPECT_EQ(doc["timing"]["lateness_mean_s"].as<double>(), 2.5e-5);
  EXPECT_EQ(doc["failure"].as<std::string>(), "");
  const YAML::Node c = doc["components"]["controller"];
  EXPECT_TRUE(c["mass_mg"].IsNull());
  EXPECT_EQ(c["power_mW"].as<double>(), 12.25);
  const YAML::Node A = c["details"]["A"];
  ASSERT_TRUE(A.IsSequence());
  ASSERT_EQ(A.size(), 2u);
  EXPECT_EQ(A[0][1].as<double>(), 1.0);
  EXPECT_EQ(A[1][0].as<double>(), -0.5);
  EXPECT_TRUE(A[1][1].IsNull());
  EXPECT_EQ(c["details"]["renderer"].as<std::string>(), "EGL\tsoftware");
  EXPECT_TRUE(doc["real_time"].as<bool>());
}

TEST(JsonWriterTest, RefusesAValueWithoutAKeyInsideAnObject) {
  JsonWriter w;
  w.BeginObject().Key("timing").BeginObject().Key("ticks").Integer(3);
  EXPECT_THAT([&] { w.Number(1.0); },
              ThrowsMessage<JsonWriterError>(AllOf(HasSubstr("Number()"), HasSubstr("Key() first"),
                                                   HasSubstr("$.timing"),
                                                   HasSubstr("latest key \"ticks\""))));
  EXPECT_THAT([&] { w.BeginArray(); }, ThrowsMessage<JsonWriterError>(HasSubstr("Key() first")));
  EXPECT_THAT([&] { JsonWriter().BeginObject().String("x"); },
              ThrowsMessage<JsonWriterError>(HasSubstr("Key() first")));
}

TEST(JsonWriterTest, RefusesAKeyOutsideAnObjectOrTwoKeysInARow) {
  EXPECT_THAT([&] { JsonWriter().Key("a"); },
              ThrowsMessage<JsonWriterError>(HasSubstr("outside an object")));
  EXPECT_THAT([&] { JsonWriter().BeginArray().Key("a"); },
              ThrowsMessage<JsonWriterError>(HasSubstr("outside an object")));
  EXPECT_THAT([&] { JsonWriter().BeginObject().Key("a").Key("b"); },
              ThrowsMessage<JsonWriterError>(HasSubstr("a value for key \"a\"")));
}

TEST(JsonWriterTest, RefusesUnbalancedEnds) {
  EXPECT_THAT([&] { JsonWriter().EndObject(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("an open object to close")));
  EXPECT_THAT([&] { JsonWriter().EndArray(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("an open array to close")));
  EXPECT_THAT([&] { JsonWriter().BeginObject().EndArray(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("EndArray() in the object at $; expected "
                                                       "EndObject()")));
  EXPECT_THAT([&] { JsonWriter().BeginArray().EndObject(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("expected EndArray()")));
  EXPECT_THAT([&] { JsonWriter().BeginObject().Key("a").EndObject(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("a value for key \"a\"")));
  EXPECT_THAT([&] { JsonWriter().BeginObject().EndObject().EndObject(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("an open object to close")));
}

TEST(JsonWriterTest, FinishRequiresExactlyOneCompleteValue) {
  EXPECT_THAT([&] { (void)JsonWriter().Finish(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("a top-level value first")));
  EXPECT_THAT([&] { (void)JsonWriter().BeginObject().Key("a").BeginArray().Finish(); },
              ThrowsMessage<JsonWriterError>(
                  AllOf(HasSubstr("in the array at $.a"), HasSubstr("EndArray() first"))));
  EXPECT_THAT([&] { (void)JsonWriter().BeginObject().Finish(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("EndObject() first")));
  EXPECT_THAT([&] { JsonWriter().BeginObject().EndObject().BeginObject(); },
              ThrowsMessage<JsonWriterError>(HasSubstr("one top-level value")));
  EXPECT_THAT([&] { JsonWriter().Null().Integer(1); },
              ThrowsMessage<JsonWriterError>(HasSubstr("one top-level value")));
  JsonWriter scalar;
  scalar.Bool(true);
  EXPECT_EQ(scalar.Finish(), "true\n");
}

TEST(JsonWriterTest, ErrorsNameThePathThroughArrays) {
  JsonWriter w;
  w.BeginObject().Key("K").BeginArray();
  w.BeginArray().Number(1).EndArray();
  w.BeginObject();
  EXPECT_THAT([&] { w.Number(2); },
              ThrowsMessage<JsonWriterError>(HasSubstr("in the object at $.K[1]")));
}

}  // namespace
}  // namespace beeloop::detail
