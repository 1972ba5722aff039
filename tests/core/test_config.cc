// the shared JSON reader: every error is one line naming the file, the field and the expectation
#include <gtest/gtest.h>

#include "core/config.h"

using namespace bipedlab;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, NamesFileAndPath) {
  auto n = ConfigNode::parse(R"({"a": {"b": [1, "x", 3.5]}})", "t.json");
  EXPECT_EQ(error_of([&] { n.at("a").at("b").at(1).as_number(0, 10); }),
            "t.json: a.b[1]: expected a number, got string");
  EXPECT_EQ(error_of([&] { n.at("a").at("c"); }), "t.json: a.c: missing field");
  EXPECT_EQ(error_of([&] { n.at("a").at("b").at(2).as_integer(0, 10); }),
            "t.json: a.b[2]: expected an integer, got a fractional number");
  EXPECT_EQ(error_of([&] { n.at("a").at("b").at(0).as_number(2, 10); }),
            "t.json: a.b[0]: expected a number in [2, 10], got 1");
  EXPECT_EQ(error_of([&] { n.at("a").expect_keys({"c"}); }),
            "t.json: a.b: unknown field (known: c)");
}

TEST(Config, InvalidJsonAndMissingFile) {
  std::string e = error_of([] { ConfigNode::parse("{\"a\": ", "bad.json"); });
  EXPECT_EQ(e.rfind("bad.json: invalid JSON: parse error", 0), 0u) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
  EXPECT_EQ(error_of([] { ConfigNode::load_file("/nonexistent/x.json"); }),
            "/nonexistent/x.json: cannot open file");
}

TEST(Config, ChoiceAndOptionals) {
  auto n = ConfigNode::parse(R"({"mode": "walk", "k": 2})", "c.json");
  EXPECT_EQ(error_of([&] {
              n.choice("mode", {"stand", "gait"});
            }),
            "c.json: mode: expected one of 'stand', 'gait', got 'walk'");
  EXPECT_EQ(n.number_or("missing", 0, 1, 0.5), 0.5);
  EXPECT_EQ(n.integer_or("k", 0, 5, 1), 2);
}

TEST(Config, HashIsStable) {
  EXPECT_EQ(fnv1a_hex(""), "cbf29ce484222325");
  EXPECT_NE(fnv1a_hex("a"), fnv1a_hex("b"));
}
