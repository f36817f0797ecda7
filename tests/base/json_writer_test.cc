// JsonWriter's layouts and escapes. The expected documents are what
// Python's json.dumps writes for the same value: separators=(",", ":") for
// the compact layout, the default separators for the spaced one, indent=2
// for the indented one.
#include "lostplot/base/json_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace lostplot {
namespace {

// {"a": 1, "b": [2, "x\ny"], "c": {}, "d": [], "e": {"f": null, "g": true}}
std::string Sample(JsonWriter json) {
  json.BeginObject();
  json.Key("a").Int(1);
  json.Key("b").BeginArray().Number(2.0).String("x\ny").EndArray();
  json.Key("c").BeginObject().EndObject();
  json.Key("d").BeginArray().EndArray();
  json.Key("e").BeginObject().Key("f").Null().Key("g").Bool(true).EndObject();
  json.EndObject();
  return json.str();
}

TEST(JsonWriterTest, CompactLayoutHasNoBlanks) {
  EXPECT_EQ(Sample(JsonWriter()),
            "{\"a\":1,\"b\":[2,\"x\\ny\"],\"c\":{},\"d\":[],"
            "\"e\":{\"f\":null,\"g\":true}}\n");
}

TEST(JsonWriterTest, SpacedLayoutIsPythonsDefault) {
  EXPECT_EQ(Sample(JsonWriter(JsonWriter::Layout::kSpaced)),
            "{\"a\": 1, \"b\": [2, \"x\\ny\"], \"c\": {}, \"d\": [], "
            "\"e\": {\"f\": null, \"g\": true}}\n");
}

TEST(JsonWriterTest, IndentedLayoutIsPythonsIndent2) {
  EXPECT_EQ(Sample(JsonWriter(JsonWriter::Layout::kIndented)),
            "{\n"
            "  \"a\": 1,\n"
            "  \"b\": [\n"
            "    2,\n"
            "    \"x\\ny\"\n"
            "  ],\n"
            "  \"c\": {},\n"
            "  \"d\": [],\n"
            "  \"e\": {\n"
            "    \"f\": null,\n"
            "    \"g\": true\n"
            "  }\n"
            "}\n");
}

TEST(JsonWriterTest, EscapesQuotesBackslashesAndControlCharacters) {
  const std::string text = std::string("q\"b\\n\nt\tr\r") + '\x01' + "\x1f" +
                           "\xc3\xa9";
  JsonWriter short_escapes;
  short_escapes.String(text);
  EXPECT_EQ(short_escapes.text(),
            "\"q\\\"b\\\\n\\nt\\tr\\r\\u0001\\u001f\xc3\xa9\"");
  JsonWriter unicode(JsonWriter::Layout::kCompact,
                     JsonWriter::ControlEscapes::kUnicode);
  unicode.String(text);
  EXPECT_EQ(unicode.text(),
            "\"q\\\"b\\\\n\\u000at\\u0009r\\u000d\\u0001\\u001f\xc3\xa9\"");
}

TEST(JsonWriterTest, NumbersRoundTripAndNonFiniteIsNull) {
  JsonWriter json;
  json.BeginArray()
      .Number(0.1)
      .Number(-1e-300)
      .Number(std::numeric_limits<double>::quiet_NaN())
      .Number(-std::numeric_limits<double>::infinity())
      .Int(-9007199254740993LL)
      .EndArray();
  EXPECT_EQ(json.str(), "[0.1,-1e-300,null,null,-9007199254740993]\n");
}

TEST(JsonWriterTest, ClearStartsTheNextDocument) {
  JsonWriter json;
  json.Reserve(64, 4);
  json.BeginObject().Key("type").String("a").EndObject();
  EXPECT_EQ(json.text(), "{\"type\":\"a\"}");
  json.Clear();
  json.BeginObject().Key("type").String("b").Key("n").Int(2).EndObject();
  EXPECT_EQ(json.text(), "{\"type\":\"b\",\"n\":2}");
}

}  // namespace
}  // namespace lostplot
