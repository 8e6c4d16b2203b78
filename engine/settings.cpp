#include "engine/settings.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include "engine/error.hpp"

namespace epc::settings {
namespace {

using nlohmann::json;

// The shortest text that reads back to v (a float as a float: 2e-3f is "0.002", 1e-4f "0.0001").
template <class T>
std::string number(T v) {
  char buf[64];
  std::to_chars_result r;
  if constexpr (std::is_floating_point_v<T>) r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general);
  else r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

bool unbounded(const Range& r) {
  return r.lo == -HUGE_VAL && r.hi == HUGE_VAL && r.multiple == 0 && r.one_of.empty();
}

// `v` into the member, or what is wrong with it (the member then unchanged).
std::string set(const Ref& ref, const json& v) {
  return std::visit(
      [&](auto* p) -> std::string {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, bool>) {
          if (!v.is_boolean()) return "must be true or false";
          *p = v.get<bool>();
        } else if constexpr (std::is_integral_v<T>) {
          if (!v.is_number_integer()) return "must be an integer";
          const bool fits = v.is_number_unsigned() ? std::in_range<T>(v.get<uint64_t>()) : std::in_range<T>(v.get<int64_t>());
          if (!fits) return std::is_unsigned_v<T> && !v.is_number_unsigned() && v.get<int64_t>() < 0 ? "must not be negative"
                                                                                       : "is too large";
          *p = v.is_number_unsigned() ? T(v.get<uint64_t>()) : T(v.get<int64_t>());
        } else if constexpr (std::is_floating_point_v<T>) {
          if (!v.is_number()) return "must be a number";
          const double d = v.get<double>();
          // A finite double beyond the float's range has no float to round to (undefined in C++).
          if (std::isfinite(d) && std::abs(d) > double(std::numeric_limits<T>::max()))
            return "is out of the range of a 32-bit float (got " + number(d) + ")";
          *p = T(d);  // a double rounded once to float, as every config before
        } else if constexpr (std::is_same_v<T, std::string>) {
          if (!v.is_string()) return "must be a string";
          *p = v.get<std::string>();
        } else {
          if (!v.is_array() || !std::all_of(v.begin(), v.end(), [](const json& e) { return e.is_string(); }))
            return "must be a list of strings";
          *p = v.get<std::vector<std::string>>();
        }
        return {};
      },
      ref);
}

// What is wrong with the member's value given its range; empty when nothing is.
std::string range_problem(const Field& f) {
  return std::visit(
      [&](auto* p) -> std::string {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, std::string>) {
          if (!f.range.contains(*p)) return "must be " + f.range.text() + " (got '" + printable(*p) + "')";
        } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
          if (!f.range.contains(double(*p))) return "must be " + f.range.text() + " (got " + number(*p) + ")";
        }
        return {};
      },
      f.value);
}

std::string show(const Ref& ref) {
  return std::visit(
      [](auto* p) -> std::string {
        using T = std::remove_pointer_t<decltype(p)>;
        if constexpr (std::is_same_v<T, bool>) return *p ? "true" : "false";
        else if constexpr (std::is_arithmetic_v<T>) return number(*p);
        else if constexpr (std::is_same_v<T, std::string>) return p->empty() ? "\"\"" : *p;
        else {
          std::string s = "[";
          for (const std::string& e : *p) s += (s.size() > 1 ? ", " : "") + e;
          return s + "]";
        }
      },
      ref);
}

const Field* find(const Fields& fields, const std::string& key) {
  for (const Field& f : fields)
    if (f.key == key) return &f;
  return nullptr;
}

bool is_section(const Fields& fields, const std::string& key) {
  return std::any_of(fields.begin(), fields.end(),
                     [&](const Field& f) { return f.key.size() > key.size() && f.key.starts_with(key + "."); });
}

void read_mapping(const json& j, const std::string& path, const Fields& fields, const Origin& origin) {
  for (const auto& [k, v] : j.items()) {
    const std::string key = path.empty() ? k : path + "." + k;
    auto fail = [&](const std::string& what) { throw Error(origin.where(key) + ": '" + printable(key) + "' " + what); };
    // A dotted key in the document ("stages.flow: ...") is not the nested one: keys name one level.
    const bool plain = k.find('.') == std::string::npos;
    if (const Field* f = plain ? find(fields, key) : nullptr) {
      if (v.is_null()) continue;
      if (std::string p = set(f->value, v); !p.empty()) fail(p);
      if (std::string p = range_problem(*f); !p.empty()) fail(p);
    } else if (const auto r = origin.removed.find(key); r != origin.removed.end()) {
      fail("is no longer a setting: " + r->second);
    } else if (!plain || !is_section(fields, key)) {
      fail("is not a known setting" + (origin.listing.empty() ? "" : " (" + origin.listing + " lists them)"));
    } else if (!v.is_null()) {
      if (!v.is_object()) fail("must be a mapping");
      read_mapping(v, key, fields, origin);
    }
  }
}

}  // namespace

bool Range::contains(double v) const {
  if (unbounded(*this)) return true;  // NaN too, as for a setting without a range
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return multiple == 0 || std::fmod(v, double(multiple)) == 0;
}

bool Range::contains(const std::string& v) const {
  return one_of.empty() || std::find(one_of.begin(), one_of.end(), v) != one_of.end();
}

std::string Range::text() const {
  if (!one_of.empty()) {
    std::string s = one_of.size() > 1 ? "one of " : "";
    for (size_t i = 0; i < one_of.size(); ++i) s += (i ? ", " : "") + one_of[i];
    return s;
  }
  if (multiple > 0 && lo == double(multiple) && !lo_open && hi == HUGE_VAL) return "a positive multiple of " + number(multiple);
  std::string s = multiple > 0 ? "a multiple of " + number(multiple) + ", " : "";
  if (lo != -HUGE_VAL && hi != HUGE_VAL)
    return s + "in " + (lo_open ? "(" : "[") + number(lo) + ", " + number(hi) + (hi_open ? ")" : "]");
  if (lo != -HUGE_VAL) return s + (lo_open ? "greater than " : "at least ") + number(lo);
  if (hi != HUGE_VAL) return s + (hi_open ? "less than " : "at most ") + number(hi);
  return multiple > 0 ? s.substr(0, s.size() - 2) : s;
}

Fields nest(const std::string& prefix, Fields inner) {
  for (Field& f : inner) f.key = prefix + "." + f.key;
  return inner;
}

std::string Origin::where(const std::string& key) const {
  const auto it = lines.find(key);
  return it == lines.end() ? name : it->second;
}

void read(const json& j, const Fields& fields, const Origin& origin) {
  if (!j.is_object()) throw Error(origin.name + ": must be a mapping of settings, got " + j.type_name());
  read_mapping(j, "", fields, origin);
}

json write(const Fields& fields) {
  json out = json::object();
  for (const Field& f : fields) {
    json* node = &out;
    for (size_t begin = 0;;) {
      const size_t dot = f.key.find('.', begin);
      node = &(*node)[f.key.substr(begin, dot - begin)];
      if (dot == std::string::npos) break;
      begin = dot + 1;
    }
    std::visit([&](auto* p) { *node = *p; }, f.value);
  }
  return out;
}

std::string out_of_range(const Fields& fields) {
  for (const Field& f : fields)
    if (std::string p = range_problem(f); !p.empty()) return "'" + f.key + "' " + p;
  return {};
}

std::string markdown_table(const Fields& fields) {
  std::string s = "| key | default | allowed | meaning |\n|---|---|---|---|\n";
  for (const Field& f : fields)
    s += "| `" + f.key + "` | " + show(f.value) + " | " + f.range.text() + " | " + f.meaning + " |\n";
  return s;
}

}  // namespace epc::settings
