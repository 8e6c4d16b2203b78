#pragma once
// Settings structs described once, by a field list: each field's key, the member it binds, the
// values it may take and a one-line meaning. The list drives the strict reader, the JSON
// writer, the range checks and the reference tables of the docs, so that adding a setting is
// adding one line (nets/model.cpp, train/config.cpp).
//
// A list is built over one struct instance (`Fields fields(StageConfig& c)`): bound to a
// default-constructed struct it also gives the defaults, and a nested struct's list is the
// same list under a key prefix (nest).
#include <cmath>
#include <cstdint>
#include <map>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace epc::settings {

// The member a field reads and writes.
using Ref = std::variant<bool*, int*, int64_t*, uint64_t*, float*, double*, std::string*, std::vector<std::string>*>;

// The values a field may take, beyond its type: an interval (either end open or closed,
// infinite by default), a multiple, or for a string a list of the allowed values.
struct Range {
  double lo = -HUGE_VAL, hi = HUGE_VAL;
  bool lo_open = false, hi_open = false;
  int64_t multiple = 0;               // > 0: the value must be a multiple of it
  std::vector<std::string> one_of;    // a string field: empty, or its allowed values

  static Range any() { return {}; }
  static Range at_least(double lo) { return {lo}; }
  static Range above(double lo) { return {lo, HUGE_VAL, true}; }
  static Range closed(double lo, double hi) { return {lo, hi}; }
  static Range open(double lo, double hi) { return {lo, hi, true, true}; }
  static Range left_open(double lo, double hi) { return {lo, hi, true}; }  // (lo, hi]
  static Range positive_multiple_of(int64_t m) { return {double(m), HUGE_VAL, false, false, m}; }
  static Range strings(std::vector<std::string> allowed) { return {-HUGE_VAL, HUGE_VAL, false, false, 0, std::move(allowed)}; }

  bool contains(double v) const;
  bool contains(const std::string& v) const;
  // "in (0, 1]", "at least 1", "a positive multiple of 64", "kitti_raw"; empty for any().
  std::string text() const;
};

struct Field {
  std::string key;      // dotted within the document: "stages.flow.lr"
  Ref value;
  Range range;
  std::string meaning;  // one line, for the docs table
};
using Fields = std::vector<Field>;

// `inner` with its keys under `prefix` ("stages.flow" + "lr" = "stages.flow.lr").
Fields nest(const std::string& prefix, Fields inner);

// Names the document a reader reads in its errors: "<where>: '<key>' <problem>".
struct Origin {
  std::string name;                          // the file, or what the document is ("model config")
  std::map<std::string, std::string> lines;  // "file:line" of a key, where known (YAML files)
  std::string listing;                       // where the known keys are listed, for unknown keys
  std::map<std::string, std::string> removed;  // keys an older version knew -> what replaces them

  std::string where(const std::string& key) const;
};

// Sets the bound members from a mapping (nested mappings for dotted keys); a key left out or
// null keeps the member's value. Strict: an unknown key, a value of the wrong type or out of
// its range is an Error naming the key where the origin knows it.
void read(const nlohmann::json& j, const Fields& fields, const Origin& origin);
// The bound members as nested mappings: the inverse of read.
nlohmann::json write(const Fields& fields);
// The first member out of its range, as "'key' must be ... (got v)"; empty when all are in range.
std::string out_of_range(const Fields& fields);
// A Markdown table (key, default, allowed values, meaning): bind the list to a default-constructed struct.
std::string markdown_table(const Fields& fields);

}  // namespace epc::settings
