#include "core/json_config.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/text.h"

namespace posemend {

nlohmann::json ConfigReference::defaults(std::size_t first) const {
  nlohmann::json out = nlohmann::json::object();
  for (std::size_t i = first; i < entries.size(); ++i) out[nlohmann::json::json_pointer(entries[i].path)] = entries[i].default_value;
  return out;
}

std::string ConfigReference::describe() const {
  std::ostringstream o;
  std::size_t width = 0;
  for (const Entry& e : entries) width = std::max(width, e.path.size() + 3 + e.default_value.dump().size());
  for (const Entry& e : entries) {
    const std::string left = e.path + " = " + e.default_value.dump();
    o << left << std::string(width - left.size() + 2, ' ') << "# " << e.description << '\n';
  }
  return o.str();
}

ConfigNode::ConfigNode(const nlohmann::json* value, std::string file, std::string path, ConfigReference* reference)
    : value_(value), file_(std::move(file)), path_(std::move(path)), reference_(reference) {
  if (value_ != nullptr && !value_->is_object())
    throw InputError({file_, 0, 0}, (path_.empty() ? "/" : path_) + ": expected an object, got " + value_->dump());
}

void ConfigNode::fail(const std::string& key, const std::string& message) const {
  throw InputError({file_, 0, 0}, path_of(key) + ": " + message);
}

bool ConfigNode::has(const std::string& key) const { return value_ != nullptr && value_->contains(key); }

const nlohmann::json* ConfigNode::raw(const std::string& key) const {
  return has(key) ? &(*value_)[key] : nullptr;
}

const nlohmann::json* ConfigNode::get(const std::string& key, const nlohmann::json& fallback, const std::string& description) {
  read_.insert(key);
  if (reference_ != nullptr) reference_->entries.push_back({path_of(key), fallback, description});
  if (!has(key)) return nullptr;
  const nlohmann::json& v = (*value_)[key];
  return v.is_null() ? nullptr : &v;
}

double ConfigNode::number(const std::string& key, double fallback, const std::string& description, double min, double max) {
  const nlohmann::json* v = get(key, fallback, description);
  if (v == nullptr) return fallback;
  if (!v->is_number()) fail(key, "expected a number, got " + v->dump());
  const double x = v->get<double>();
  if (!std::isfinite(x) || x < min || x > max) {
    std::ostringstream range;
    range << "expected a number in [" << min << ", " << max << "], got " << v->dump();
    fail(key, range.str());
  }
  return x;
}

std::int64_t ConfigNode::integer(const std::string& key, std::int64_t fallback, const std::string& description, std::int64_t min,
                                 std::int64_t max) {
  const nlohmann::json* v = get(key, fallback, description);
  if (v == nullptr) return fallback;
  if (!v->is_number_integer()) fail(key, "expected an integer, got " + v->dump());
  const std::int64_t x = v->get<std::int64_t>();
  if (x < min || x > max) fail(key, "expected an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " + v->dump());
  return x;
}

bool ConfigNode::boolean(const std::string& key, bool fallback, const std::string& description) {
  const nlohmann::json* v = get(key, fallback, description);
  if (v == nullptr) return fallback;
  if (!v->is_boolean()) fail(key, "expected true or false, got " + v->dump());
  return v->get<bool>();
}

std::string ConfigNode::string(const std::string& key, const std::string& fallback, const std::string& description) {
  const nlohmann::json* v = get(key, fallback, description);
  if (v == nullptr) return fallback;
  if (!v->is_string()) fail(key, "expected a string, got " + v->dump());
  return v->get<std::string>();
}

std::string ConfigNode::choice(const std::string& key, const std::string& fallback, const std::vector<std::string>& options,
                               const std::string& description) {
  std::string all;
  for (const auto& o : options) all += (all.empty() ? "" : ", ") + o;
  const std::string s = string(key, fallback, description + " (" + all + ")");
  for (const auto& o : options)
    if (s == o) return s;
  fail(key, "expected one of " + all + ", got \"" + s + "\"");
}

std::vector<std::string> ConfigNode::strings(const std::string& key, const std::vector<std::string>& fallback,
                                             const std::string& description) {
  const nlohmann::json* v = get(key, fallback, description);
  if (v == nullptr) return fallback;
  if (!v->is_array()) fail(key, "expected an array of strings, got " + v->dump());
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v->size(); ++i) {
    if (!(*v)[i].is_string()) fail(key + "/" + std::to_string(i), "expected a string, got " + (*v)[i].dump());
    out.push_back((*v)[i].get<std::string>());
  }
  return out;
}

std::vector<double> ConfigNode::numbers(const std::string& key, const std::vector<double>& fallback, const std::string& description) {
  const nlohmann::json* v = get(key, fallback, description);
  if (v == nullptr) return fallback;
  if (!v->is_array()) fail(key, "expected an array of numbers, got " + v->dump());
  std::vector<double> out;
  for (std::size_t i = 0; i < v->size(); ++i) {
    if (!(*v)[i].is_number()) fail(key + "/" + std::to_string(i), "expected a number, got " + (*v)[i].dump());
    out.push_back((*v)[i].get<double>());
  }
  return out;
}

const nlohmann::json& ConfigNode::array(const std::string& key, const std::string& description) {
  const nlohmann::json* v = get(key, nlohmann::json::array(), description);
  if (v == nullptr) fail(key, "missing, expected an array");
  if (!v->is_array()) fail(key, "expected an array, got " + printable(v->dump(), 80));
  return *v;
}

ConfigNode ConfigNode::child(const std::string& key) {
  read_.insert(key);
  const nlohmann::json* v = has(key) ? &(*value_)[key] : nullptr;
  if (v != nullptr && !v->is_object()) fail(key, "expected an object, got " + v->dump());
  return ConfigNode(v, file_, path_of(key), reference_);
}

void ConfigNode::finish() const {
  if (value_ == nullptr) return;
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    if (read_.count(it.key()) != 0) continue;
    std::string known;
    for (const auto& k : read_) known += (known.empty() ? "" : ", ") + k;
    fail(it.key(), "unknown key, expected one of " + known);
  }
}

namespace {

// Where byte `offset` of `text` is, as a location (1-based line and column). A text that is one
// line of a stream (`first_line` > 0) keeps that line number.
SourceLocation locate(std::string_view text, std::size_t offset, const std::string& source, int first_line) {
  int line = first_line > 0 ? first_line : 1, col = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {source, line, col};
}

// One pass over the text before nlohmann sees it, for what nlohmann cannot locate or would crash
// on: nesting depth, duplicate keys and numbers out of a double's range. It only has to be right
// for syntactically valid JSON (nlohmann parses, and reports syntax errors, afterwards) and must
// never read out of bounds on anything else.
class JsonPrescan {
 public:
  JsonPrescan(std::string_view text, const std::string& source, int line, const JsonLimits& limits)
      : t_(text), source_(source), line_(line), limits_(limits) {}

  void run() {
    std::size_t i = 0;
    while (i < t_.size()) {
      const char c = t_[i];
      if (c == '"') {
        i = string_token(i);
      } else if (c == '{' || c == '[') {
        if (static_cast<int>(stack_.size()) >= limits_.max_depth)
          fail(i, "JSON nested deeper than " + std::to_string(limits_.max_depth) + " levels");
        stack_.push_back({c == '{', {}});
        expect_key_ = c == '{';
        ++i;
      } else if (c == '}' || c == ']') {
        if (!stack_.empty()) stack_.pop_back();
        expect_key_ = false;
        ++i;
      } else if (c == ',') {
        expect_key_ = !stack_.empty() && stack_.back().object;
        ++i;
      } else if (c == '-' || (c >= '0' && c <= '9')) {
        i = number_token(i);
      } else {
        ++i;
      }
    }
  }

 private:
  struct Level {
    bool object;
    std::set<std::string> keys;
  };

  [[noreturn]] void fail(std::size_t offset, const std::string& message) const {
    throw InputError(locate(t_, offset, source_, line_), message);
  }

  std::size_t string_token(std::size_t start) {
    std::size_t i = start + 1;
    bool escaped = false;
    while (i < t_.size() && (t_[i] != '"' || escaped)) {
      escaped = !escaped && t_[i] == '\\';
      ++i;
    }
    const std::size_t end = std::min(i + 1, t_.size());
    if (expect_key_ && !stack_.empty()) {
      std::string key(t_.substr(start + 1, i - start - 1));
      if (escaped || key.find('\\') != std::string::npos) {
        try {
          key = nlohmann::json::parse(t_.substr(start, end - start)).get<std::string>();
        } catch (const nlohmann::json::exception&) {
          // A malformed string: nlohmann reports it with its position afterwards.
        }
      }
      if (!stack_.back().keys.insert(key).second)
        fail(start, "duplicate key \"" + clip(key) + "\" in one object (each key may appear once)");
      expect_key_ = false;
    }
    return end;
  }

  std::size_t number_token(std::size_t start) {
    std::size_t i = start;
    while (i < t_.size() && (std::isdigit(static_cast<unsigned char>(t_[i])) || t_[i] == '-' || t_[i] == '+' ||
                             t_[i] == '.' || t_[i] == 'e' || t_[i] == 'E'))
      ++i;
    const std::string_view token = t_.substr(start, i - start);
    double x = 0;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), x);
    // Out of range is an overflow unless the exponent is negative (an underflow, which nlohmann
    // reads as a tiny number or zero, as strtod does).
    const std::size_t e = token.find_first_of("eE");
    const bool underflow = e != std::string_view::npos && e + 1 < token.size() && token[e + 1] == '-';
    if (ec == std::errc::result_out_of_range && !underflow)
      fail(start, "number " + clip(token) + " is out of the range of a double (about 1.8e308)");
    return i;
  }

  static std::string clip(std::string_view token) {
    return token.size() <= 40 ? std::string(token) : std::string(token.substr(0, 40)) + "...";
  }

  std::string_view t_;
  const std::string& source_;
  int line_;
  JsonLimits limits_;
  std::vector<Level> stack_;
  bool expect_key_ = false;
};

}  // namespace

nlohmann::json parse_json_text(std::string_view text, const std::string& source, int line, const JsonLimits& limits) {
  JsonPrescan(text, source, line, limits).run();
  try {
    return nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::parse_error& e) {
    std::string what = e.what();
    if (const auto p = what.find("syntax error"); p != std::string::npos) what = what.substr(p);
    throw InputError(locate(text, e.byte > 0 ? e.byte - 1 : 0, source, line), "invalid JSON: " + what);
  } catch (const nlohmann::json::exception& e) {
    // Anything the prescan did not catch first (it should catch all number overflows).
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    throw InputError({source, line, 0}, "invalid JSON: " + what);
  }
}

nlohmann::json read_json_file(const std::string& path) { return parse_json_text(read_text_file(path), path); }

}  // namespace posemend
