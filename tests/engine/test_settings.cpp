// settings: a field list drives the strict reader, the writer, the range checks and the docs table.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "engine/error.hpp"
#include "engine/settings.hpp"

namespace epc::settings {
namespace {

using nlohmann::json;

struct Inner {
  bool on = true;
  int64_t steps = 3;
};
struct Outer {
  int count = 2;
  float rate = 0.5f;
  std::string mode = "a";
  Inner inner;
};

Fields fields(Outer& o) {
  Fields f{{"count", &o.count, Range::closed(1, 4), "how many"},
           {"rate", &o.rate, Range::left_open(0, 1), "a fraction"},
           {"mode", &o.mode, Range::strings({"a", "b"}), "the mode"}};
  for (Field& x : nest("in.ner", {{"on", &o.inner.on, Range::any(), "switch"},
                                  {"steps", &o.inner.steps, Range::at_least(0), "steps"}}))
    f.push_back(std::move(x));
  return f;
}

std::string error_of(const json& j) {
  Outer o;
  try {
    read(j, fields(o), {"doc", {{"count", "doc.yaml:7"}}, "the list"});
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Settings, ReadWriteRoundTripOverNestedKeys) {
  Outer o;
  read(json{{"count", 3}, {"rate", 1}, {"in", {{"ner", {{"steps", 9}, {"on", nullptr}}}}}}, fields(o), {"doc"});
  EXPECT_EQ(o.count, 3);
  EXPECT_EQ(o.rate, 1.0f);
  EXPECT_EQ(o.inner.steps, 9);
  EXPECT_TRUE(o.inner.on);  // null keeps the value
  const json j = write(fields(o));
  EXPECT_EQ(j, json::parse(R"({"count":3,"rate":1.0,"mode":"a","in":{"ner":{"on":true,"steps":9}}})"));
  Outer back;
  read(j, fields(back), {"doc"});
  EXPECT_EQ(write(fields(back)), j);
}

TEST(Settings, ErrorsNameTheKeyAndWhereItIs) {
  EXPECT_EQ(error_of(json{{"count", 9}}), "doc.yaml:7: 'count' must be in [1, 4] (got 9)");
  EXPECT_EQ(error_of(json{{"count", 1.5}}), "doc.yaml:7: 'count' must be an integer");
  EXPECT_EQ(error_of(json{{"count", int64_t(1) << 40}}), "doc.yaml:7: 'count' is too large");
  EXPECT_EQ(error_of(json{{"rate", 0}}), "doc: 'rate' must be in (0, 1] (got 0)");
  EXPECT_EQ(error_of(json{{"mode", "c"}}), "doc: 'mode' must be one of a, b (got 'c')");
  EXPECT_EQ(error_of(json{{"in", {{"ner", {{"stepz", 1}}}}}}), "doc: 'in.ner.stepz' is not a known setting (the list lists them)");
  EXPECT_EQ(error_of(json{{"in", 1}}), "doc: 'in' must be a mapping");
  EXPECT_EQ(error_of(json{{"in.ner", json::object()}}), "doc: 'in.ner' is not a known setting (the list lists them)");
  EXPECT_EQ(error_of(json::array()), "doc: must be a mapping of settings, got array");
  Outer o;
  o.inner.steps = -1;
  EXPECT_EQ(out_of_range(fields(o)), "'in.ner.steps' must be at least 0 (got -1)");
}

TEST(Settings, RangesAndTheDocsTable) {
  EXPECT_EQ(Range::positive_multiple_of(64).text(), "a positive multiple of 64");
  EXPECT_FALSE(Range::positive_multiple_of(64).contains(0));
  EXPECT_FALSE(Range::positive_multiple_of(64).contains(100));
  EXPECT_TRUE(Range::positive_multiple_of(64).contains(128));
  EXPECT_EQ(Range::above(0).text(), "greater than 0");
  EXPECT_EQ(Range::open(0, 1).text(), "in (0, 1)");
  EXPECT_TRUE(Range::any().contains(std::nan("")));  // a setting without a range takes anything
  EXPECT_FALSE(Range::open(0, 1).contains(std::nan("")));
  Outer defaults;
  EXPECT_EQ(markdown_table(fields(defaults)),
            "| key | default | allowed | meaning |\n|---|---|---|---|\n"
            "| `count` | 2 | in [1, 4] | how many |\n"
            "| `rate` | 0.5 | in (0, 1] | a fraction |\n"
            "| `mode` | a | one of a, b | the mode |\n"
            "| `in.ner.on` | true |  | switch |\n"
            "| `in.ner.steps` | 3 | at least 0 | steps |\n");
}

}  // namespace
}  // namespace epc::settings
