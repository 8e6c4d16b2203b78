#include "train/yaml_subset.hpp"

#include <cctype>
#include <charconv>
#include <fstream>
#include <sstream>
#include <vector>

#include "engine/error.hpp"

namespace epc::train {
namespace {

using nlohmann::json;

struct Line {
  int number = 0;   // 1-based
  int indent = 0;
  std::string text; // without indentation, comment and trailing spaces
};

std::string strip_comment(const std::string& s) {
  bool single = false, dbl = false;
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '\'' && !dbl) single = !single;
    else if (c == '"' && !single) dbl = !dbl;
    else if (c == '#' && !single && !dbl && (i == 0 || s[i - 1] == ' ')) return s.substr(0, i);
  }
  return s;
}

std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && s[a] == ' ') ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\r')) --b;
  return s.substr(a, b - a);
}

class Parser {
 public:
  Parser(std::vector<Line> lines, std::string source) : lines_(std::move(lines)), source_(std::move(source)) {}

  json document() {
    if (lines_.empty()) return json::object();
    if (lines_[0].indent != 0) fail(lines_[0], "the document must start at column 1");
    json v = block(0);
    if (pos_ < lines_.size()) fail(lines_[pos_], "unexpected indentation");
    return v;
  }

 private:
  [[noreturn]] void fail(const Line& l, const std::string& what) const {
    throw Error(source_ + ":" + std::to_string(l.number) + ": " + what + " (in \"" + l.text + "\")");
  }

  json block(int indent) {
    const Line& first = lines_[pos_];
    if (first.text.rfind("- ", 0) == 0 || first.text == "-") return sequence(indent);
    return mapping(indent);
  }

  json sequence(int indent) {
    json out = json::array();
    while (pos_ < lines_.size() && lines_[pos_].indent == indent) {
      const Line& l = lines_[pos_];
      if (!(l.text.rfind("- ", 0) == 0 || l.text == "-")) fail(l, "expected a sequence item '- value'");
      const std::string item = trim(l.text.substr(1));
      if (item.empty()) fail(l, "nested blocks inside sequences are not supported; write the item on the same line");
      out.push_back(value(item, l));
      ++pos_;
    }
    return out;
  }

  json mapping(int indent) {
    json out = json::object();
    while (pos_ < lines_.size() && lines_[pos_].indent == indent) {
      const Line& l = lines_[pos_];
      const size_t colon = key_end(l);
      const std::string key = unquote(trim(l.text.substr(0, colon)), l);
      if (key.empty()) fail(l, "empty key");
      if (out.contains(key)) fail(l, "duplicate key '" + key + "'");
      const std::string rest = trim(l.text.substr(colon + 1));
      ++pos_;
      if (!rest.empty()) {
        out[key] = value(rest, l);
      } else if (pos_ < lines_.size() && lines_[pos_].indent > indent) {
        out[key] = block(lines_[pos_].indent);
      } else {
        out[key] = nullptr;
      }
    }
    if (pos_ < lines_.size() && lines_[pos_].indent > indent) fail(lines_[pos_], "unexpected indentation");
    return out;
  }

  size_t key_end(const Line& l) const {
    bool single = false, dbl = false;
    for (size_t i = 0; i < l.text.size(); ++i) {
      const char c = l.text[i];
      if (c == '\'' && !dbl) single = !single;
      else if (c == '"' && !single) dbl = !dbl;
      else if (c == ':' && !single && !dbl && (i + 1 == l.text.size() || l.text[i + 1] == ' ')) return i;
    }
    fail(l, "expected 'key: value'");
  }

  std::string unquote(const std::string& s, const Line& l) const {
    if (s.size() >= 2 && ((s.front() == '"' && s.back() == '"') || (s.front() == '\'' && s.back() == '\'')))
      return s.substr(1, s.size() - 2);
    if (!s.empty() && (s.front() == '"' || s.front() == '\'')) fail(l, "unterminated quote");
    return s;
  }

  json value(const std::string& s, const Line& l) const {
    if (s.front() == '[') {
      if (s.back() != ']') fail(l, "a flow sequence must close on the same line");
      json out = json::array();
      const std::string inner = trim(s.substr(1, s.size() - 2));
      if (inner.empty()) return out;
      std::stringstream ss(inner);
      std::string item;
      while (std::getline(ss, item, ',')) {
        item = trim(item);
        if (item.empty()) fail(l, "empty item in a flow sequence");
        out.push_back(scalar(item, l));
      }
      return out;
    }
    if (s.front() == '{' || s.front() == '&' || s.front() == '*' || s.front() == '|' || s.front() == '>' ||
        s.front() == '!')
      fail(l, "this YAML feature is not supported in configs");
    return scalar(s, l);
  }

  json scalar(const std::string& s, const Line& l) const {
    if (s.front() == '"' || s.front() == '\'') return unquote(s, l);
    if (s == "true" || s == "True" || s == "TRUE") return true;
    if (s == "false" || s == "False" || s == "FALSE") return false;
    if (s == "null" || s == "~" || s == "Null" || s == "NULL") return nullptr;
    int64_t i = 0;
    auto [pi, ei] = std::from_chars(s.data(), s.data() + s.size(), i);
    if (ei == std::errc() && pi == s.data() + s.size()) return i;
    double d = 0;
    auto [pd, ed] = std::from_chars(s.data(), s.data() + s.size(), d);
    if (ed == std::errc() && pd == s.data() + s.size()) return d;
    return s;
  }

  std::vector<Line> lines_;
  std::string source_;
  size_t pos_ = 0;
};

}  // namespace

json parse_yaml_subset(const std::string& text, const std::string& source_name) {
  std::vector<Line> lines;
  std::stringstream ss(text);
  std::string raw;
  int number = 0;
  while (std::getline(ss, raw)) {
    ++number;
    if (raw.find('\t') != std::string::npos && trim(strip_comment(raw)).size() > 0 &&
        raw.find_first_not_of(' ') != std::string::npos && raw[raw.find_first_not_of(' ')] == '\t')
      throw Error(source_name + ":" + std::to_string(number) + ": tabs are not allowed for indentation");
    const std::string body = strip_comment(raw);
    const std::string t = trim(body);
    if (t.empty() || t == "---") continue;
    Line l;
    l.number = number;
    l.indent = int(body.find_first_not_of(' '));
    l.text = t;
    lines.push_back(std::move(l));
  }
  return Parser(std::move(lines), source_name).document();
}

json read_yaml_subset(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw Error("cannot read config " + file.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_yaml_subset(ss.str(), file.string());
}

}  // namespace epc::train
