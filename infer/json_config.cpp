#include "infer/json_config.h"

#include <cmath>
#include <sstream>

#include "mocap/error.h"
#include "mocap/text.h"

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

long ConfigNode::integer(const std::string& key, long fallback, const std::string& description, long min, long max) {
  const nlohmann::json* v = get(key, fallback, description);
  if (v == nullptr) return fallback;
  if (!v->is_number_integer()) fail(key, "expected an integer, got " + v->dump());
  const long x = v->get<long>();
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

nlohmann::json read_json_file(const std::string& path) {
  const std::string text = read_text_file(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Convert the byte offset to a line and column.
    int line = 1, col = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    std::string what = e.what();
    if (const auto p = what.find("syntax error"); p != std::string::npos) what = what.substr(p);
    throw InputError({path, line, col}, "invalid JSON: " + what);
  } catch (const nlohmann::json::out_of_range& e) {
    // A number beyond double's range (1e400): nlohmann names the token but not its place, so
    // locate its first occurrence.
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    int line = 1, col = 1;
    const auto q = what.find('\'');
    const std::size_t at = q == std::string::npos ? std::string::npos : text.find(what.substr(q + 1, what.rfind('\'') - q - 1));
    for (std::size_t i = 0; at != std::string::npos && i < at; ++i) {
      col = text[i] == '\n' ? 1 : col + 1;
      line += text[i] == '\n';
    }
    throw InputError({path, at == std::string::npos ? 0 : line, at == std::string::npos ? 0 : col}, "invalid JSON: " + what);
  }
}

}  // namespace posemend
