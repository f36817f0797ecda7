// The shared strict YAML reader: every message names the file, the line and
// the key, in the wording its caller chose.
#include "lostplot/base/yaml_reader.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace lostplot {
namespace {

YAML::Node Doc(const std::string& text) { return YAML::Load(text); }

// A wording unlike the default in every field a test below looks at.
YamlWording Terse() {
  YamlWording terse;
  terse.describe = nullptr;  // no ", got ..."
  terse.null_string_is_empty = true;
  terse.non_scalar_key = "bad key";
  terse.top_level_key = "(document)";
  return terse;
}

TEST(YamlReaderTest, LoadNamesTheLineOfASyntaxError) {
  YAML::Node root;
  EXPECT_TRUE(YamlReader("a.yaml").Load("x: 1\n", &root).ok());
  const Status s = YamlReader("a.yaml").Load("x: 1\ny: [\n", &root);
  EXPECT_EQ(s.code(), StatusCode::kConfigError);
  EXPECT_EQ(s.message().rfind("a.yaml: line 3: not valid YAML: ", 0), 0u)
      << s.message();
}

TEST(YamlReaderTest, ErrorNamesLineAndKeyAndLeavesTheLineOutWhenAbsent) {
  const YamlReader r("a.yaml");
  const YAML::Node root = Doc("x: 1\ny: 2\n");
  EXPECT_EQ(r.Error(root["y"], "y", "bad").message(), "a.yaml: line 2: key 'y': bad");
  EXPECT_EQ(r.Error(root["z"], "z", "bad").message(), "a.yaml: key 'z': bad");
  EXPECT_EQ(r.Error(root, "", "bad").message(), "a.yaml: line 1: key '': bad");
  YamlWording no_empty_key;
  no_empty_key.name_empty_key = false;
  EXPECT_EQ(YamlReader("a.yaml", no_empty_key).Error(root, "", "bad").message(),
            "a.yaml: line 1: bad");
}

TEST(YamlReaderTest, MapNamesAnUnknownKeyWithTheAllowedOnes) {
  const YAML::Node root = Doc("a: 1\nsub:\n  b: 2\n  c: 3\n");
  const YamlReader r("a.yaml");
  EXPECT_TRUE(r.Map(root, "", {"a", "sub"}).ok());
  EXPECT_EQ(r.Map(root["sub"], "sub", {"b"}).message(),
            "a.yaml: line 4: key 'sub.c': unknown key (allowed here: b)");
  EXPECT_EQ(r.Map(root["a"], "a", {"b"}).message(),
            "a.yaml: line 1: key 'a': expected a map");
  EXPECT_EQ(YamlReader("a.yaml", Terse()).Map(Doc("5"), "", {"a"}).message(),
            "a.yaml: line 1: key '(document)': expected a map");
}

TEST(YamlReaderTest, NonScalarKeysAreAnErrorOrLeftToYamlCpp) {
  const YAML::Node root = Doc("? [x]\n: 1\n");
  EXPECT_EQ(YamlReader("a.yaml").Map(root, "", {"a"}).message(),
            "a.yaml: line 1: key '': map keys must be plain names");
  EXPECT_EQ(YamlReader("a.yaml", Terse()).Map(root, "", {"a"}).message(),
            "a.yaml: line 1: key '': bad key");
  YamlWording yaml_cpp_keys;
  yaml_cpp_keys.non_scalar_key = "";
  EXPECT_THROW(YamlReader("a.yaml", yaml_cpp_keys).Map(root, "", {"a"}),
               YAML::BadConversion);
}

TEST(YamlReaderTest, NumberChecksPresenceTypeAndRange) {
  const YAML::Node root = Doc("x: 0.5\ny: abc\nz: 7\n");
  const YamlReader r("a.yaml");
  double v = -1.0;
  EXPECT_TRUE(r.Number(root, "", "x", true, 0, 1, &v).ok());
  EXPECT_EQ(v, 0.5);
  v = -1.0;
  EXPECT_TRUE(r.Number(root, "", "absent", false, 0, 1, &v).ok());
  EXPECT_EQ(v, -1.0);
  EXPECT_EQ(r.Number(root, "s", "absent", true, 0, 1, &v).message(),
            "a.yaml: line 1: key 's.absent': missing (required)");
  EXPECT_EQ(r.Number(root, "", "y", false, 0, 1, &v).message(),
            "a.yaml: line 2: key 'y': expected a number, got 'abc'");
  EXPECT_EQ(YamlReader("a.yaml", Terse()).Number(root, "", "y", false, 0, 1, &v).message(),
            "a.yaml: line 2: key 'y': expected a number");
  EXPECT_EQ(r.Number(root, "", "z", false, 0, 1, &v).message(),
            "a.yaml: line 3: key 'z': must be in [0, 1], got 7");
}

TEST(YamlReaderTest, IntegerAndNumberOrNull) {
  const YAML::Node root = Doc("n: 3\nf: 2.5\nnull_value: ~\n");
  const YamlReader r("a.yaml");
  long long n = 0;
  EXPECT_TRUE(r.Integer(root, "", "n", true, 0, 10, &n).ok());
  EXPECT_EQ(n, 3);
  int i = 0;
  EXPECT_EQ(r.Integer(root, "", "f", false, 0, 10, &i).message(),
            "a.yaml: line 2: key 'f': expected an integer, got '2.5'");
  double v = 0.0;
  EXPECT_TRUE(r.NumberOrNull(root, "", "null_value", 0, 1, &v).ok());
  EXPECT_TRUE(std::isnan(v));
}

TEST(YamlReaderTest, FiniteNumberAndNumberList) {
  const YAML::Node root = Doc("x: .inf\nlist: [1, 2, nan]\nok: [1, 2.5]\n");
  const YamlReader r("a.yaml");
  double v = 0.0;
  EXPECT_EQ(r.FiniteNumber(root, "", "x", &v).message(),
            "a.yaml: line 1: key 'x': expected a finite number, got '.inf'");
  std::vector<double> list;
  EXPECT_EQ(r.NumberList(root, "", "list", &list).message(),
            "a.yaml: line 2: key 'list[2]': expected a finite number, got 'nan'");
  ASSERT_TRUE(r.NumberList(root, "", "ok", &list).ok());
  EXPECT_EQ(list, (std::vector<double>{1.0, 2.5}));
}

TEST(YamlReaderTest, BoolStringAndChoice) {
  const YAML::Node root = Doc("b: yes\ns: ~\nc: second\nd: [1]\n");
  const YamlReader r("a.yaml");
  bool b = false;
  EXPECT_EQ(r.Bool(root, "", "b", &b).message(),
            "a.yaml: line 1: key 'b': expected true or false, got 'yes'");
  std::string s = "before";
  EXPECT_EQ(r.String(root, "", "s", &s).message(),
            "a.yaml: line 2: key 's': expected a string, got null");
  EXPECT_TRUE(YamlReader("a.yaml", Terse()).String(root, "", "s", &s).ok());
  EXPECT_EQ(s, "");
  int index = -1;
  EXPECT_TRUE(r.Choice(root, "", "c", {"first", "second"}, &index).ok());
  EXPECT_EQ(index, 1);
  EXPECT_EQ(r.Choice(root, "", "d", {"first", "second"}, &index).message(),
            "a.yaml: line 4: key 'd': expected one of first, second, got a list");
}

}  // namespace
}  // namespace lostplot
