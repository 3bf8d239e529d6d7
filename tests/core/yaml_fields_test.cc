// The YAML field visitor (core/yaml_fields.h): one field list read onto
// defaults and written back; every error names file, line and key.
#include "core/yaml_fields.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <string>

#include "core/error.h"

namespace calica {
namespace {

using yaml_fields::LoadYamlDocument;
using yaml_fields::LoadYamlMap;
using yaml_fields::Reader;
using yaml_fields::Writer;

struct Params {
  int count = 3;
  double gain = 0.5;
  uint64_t seed = 1;
  bool enabled = true;
  std::string name = "x";
  std::string mode = "fast";
  std::array<double, 3> t = {0.0, 0.0, 0.0};
  double inner_m = 2.0;
};

template <typename V>
void Visit(V& v, Params& p) {
  v.Field("count", p.count, 0, 10);
  v.Field("gain", p.gain);  // unbounded
  v.Field("seed", p.seed);
  v.Field("enabled", p.enabled);
  v.Field("name", p.name);
  v.Field("mode", p.mode, {"fast", "slow"});
  v.Field("t", p.t, -1.0, 1.0);
  v.Section("inner", [&] { v.Field("inner_m", p.inner_m, 0.0, 100.0); });
}

Params Read(const std::string& text, bool null_sections = false) {
  const YAML::Node root = LoadYamlMap(text, "f.yaml", "keys");
  Params p;
  Reader r(root, "f.yaml");
  if (null_sections) r.AllowNullSections();
  Visit(r, p);
  r.CheckNoUnknownKeys();
  return p;
}

std::string ErrorOf(const std::string& text, bool null_sections = false) {
  try {
    Read(text, null_sections);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string Written(Params p) {
  YAML::Emitter out;
  Writer w(out);
  out << YAML::BeginMap;
  Visit(w, p);
  out << YAML::EndMap;
  return out.c_str();
}

TEST(YamlFields, ReadsOntoDefaultsAndWritesEveryKeyBack) {
  const Params p = Read("count: 7\nseed: 18446744073709551615\ninner: {inner_m: 4.5}\n");
  EXPECT_EQ(p.count, 7);
  EXPECT_EQ(p.seed, UINT64_MAX);  // all 64 bits, not through a double
  EXPECT_EQ(p.inner_m, 4.5);
  EXPECT_EQ(p.gain, 0.5);  // untouched default
  Params q;
  q.gain = 0.1;  // shortest text that reads back: "0.1"
  q.t = {0.25, -1.0, 1e-3};
  q.mode = "slow";
  const std::string yaml = Written(q);
  EXPECT_NE(yaml.find("gain: 0.1\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("t: [0.25, -1.0, 0.001]"), std::string::npos) << yaml;
  const Params back = Read(yaml);
  EXPECT_EQ(back.gain, 0.1);
  EXPECT_EQ(back.t, q.t);
  EXPECT_EQ(back.mode, "slow");
  EXPECT_EQ(Written(back), yaml);
}

TEST(YamlFields, ErrorsNameFileLineAndKey) {
  EXPECT_EQ(ErrorOf("count: 11\n"), "f.yaml:1: key 'count': value 11 outside [0, 10]");
  EXPECT_EQ(ErrorOf("name: a\ngain: abc\n"), "f.yaml:2: key 'gain': expected a number, got 'abc'");
  EXPECT_EQ(ErrorOf("gain: .inf\n"), "f.yaml:1: key 'gain': value must be finite");
  EXPECT_EQ(ErrorOf("enabled: maybe\n"), "f.yaml:1: key 'enabled': expected true or false, got 'maybe'");
  EXPECT_EQ(ErrorOf("mode: medium\n"), "f.yaml:1: key 'mode': value 'medium' is not one of: fast, slow");
  EXPECT_EQ(ErrorOf("t: [0, 2, 0]\n"), "f.yaml:1: key 't': value 2 outside [-1.0, 1.0]");
  EXPECT_EQ(ErrorOf("inner:\n  inner_m: 1\n  outer: 2\n"),
            "f.yaml:3: key 'inner.outer': unknown key (known here: inner_m)");
  EXPECT_EQ(ErrorOf("inner: 5\n"), "f.yaml:1: key 'inner': expected a map of keys");
  EXPECT_EQ(ErrorOf("count: 1\ninner:\n  inner_m: 1\n  inner_m: 2\n"), "f.yaml:4: key 'inner.inner_m': duplicate key");
  EXPECT_EQ(ErrorOf("count: [1\n").rfind("f.yaml:", 0), 0u);
  EXPECT_NE(ErrorOf("count: [1\n").find("YAML syntax"), std::string::npos);
  EXPECT_EQ(ErrorOf("- a\n- b\n"), "f.yaml: expected a YAML map with keys");
}

TEST(YamlFields, NullSectionsOnlyWhenAllowed) {
  // (yaml-cpp marks an empty value where the next token starts: line 2.)
  EXPECT_NE(ErrorOf("inner:\n").find("key 'inner': expected a map of keys"), std::string::npos);
  EXPECT_EQ(Read("inner:\n", /*null_sections=*/true).inner_m, 2.0);
  EXPECT_EQ(Read("inner: ~\ncount: 2\n", true).count, 2);
}

TEST(YamlFields, RequireRawAndKeyPath) {
  const YAML::Node root = LoadYamlMap("name: a\nrows: [1, 2]\n", "g.yaml", "keys");
  Reader r(root, "g.yaml", "top");
  EXPECT_NO_THROW(r.Require("name"));
  try {
    r.Require("count");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), "g.yaml");
    EXPECT_NE(std::string(e.what()).find("key 'top.count': missing"), std::string::npos) << e.what();
  }
  std::string name;
  r.Field("name", name);
  EXPECT_EQ(r.Raw("rows").size(), 2u);  // read by hand, and known to the unknown-key check
  EXPECT_NO_THROW(r.CheckNoUnknownKeys());
  EXPECT_EQ(r.KeyPath("rows[1]"), "top.rows[1]");
}

TEST(YamlFields, DocumentsOfAnyKindAndTheirLimits) {
  EXPECT_TRUE(LoadYamlDocument("", "e.yaml").IsNull());  // an empty text: no keys
  EXPECT_TRUE(LoadYamlDocument("[1, 2]", "e.yaml").IsSequence());
  try {
    LoadYamlDocument("a:\n  - {b: 1, b: 2}\n", "e.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "e.yaml:2: key 'a[0].b': duplicate key");
  }
  // Deeper than 64 levels: refused before any reader walks it.
  EXPECT_THROW(LoadYamlDocument(std::string(100, '[') + std::string(100, ']'), "e.yaml"), InputError);
}

}  // namespace
}  // namespace calica
