// Reading JSON configs with every default in code: each key is read through ConfigNode, which
// checks its type and range, names the JSON path in every error
// (`prepare.json: /noise/sigma: expected a number >= 0, got -3`), rejects unknown keys, and
// records (path, default, description) so that the complete reference config can be printed by
// reading an empty one.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace posemend {

// The reference config collected while reading: one entry per key, in reading order.
struct ConfigReference {
  struct Entry {
    std::string path;
    nlohmann::json default_value;
    std::string description;
  };
  std::vector<Entry> entries;
  // The defaults as one JSON document (of the entries from index `first` on).
  nlohmann::json defaults(std::size_t first = 0) const;
  // `path = default   # description`, one line per key.
  std::string describe() const;
};

class ConfigNode {
 public:
  // `value` may be null (every key takes its default). `file` names the source in errors.
  ConfigNode(const nlohmann::json* value, std::string file, std::string path, ConfigReference* reference);

  double number(const std::string& key, double fallback, const std::string& description, double min = -1e300,
                double max = 1e300);
  // std::int64_t, not long: 32 bits on Windows.
  std::int64_t integer(const std::string& key, std::int64_t fallback, const std::string& description,
                       std::int64_t min = -(std::int64_t{1} << 62), std::int64_t max = std::int64_t{1} << 62);
  bool boolean(const std::string& key, bool fallback, const std::string& description);
  std::string string(const std::string& key, const std::string& fallback, const std::string& description);
  std::string choice(const std::string& key, const std::string& fallback, const std::vector<std::string>& options,
                     const std::string& description);
  std::vector<std::string> strings(const std::string& key, const std::vector<std::string>& fallback,
                                   const std::string& description);
  std::vector<double> numbers(const std::string& key, const std::vector<double>& fallback, const std::string& description);
  // A key whose value must be an array (present, of any elements; the caller reads them, e.g.
  // with ConfigNode(&element, file, path_of(key) + "/" + index, nullptr)).
  const nlohmann::json& array(const std::string& key, const std::string& description);
  // A nested object; call finish() on it too.
  ConfigNode child(const std::string& key);
  // True when the key is present in the JSON.
  bool has(const std::string& key) const;
  const nlohmann::json* raw(const std::string& key) const;
  // Rejects keys that were never read.
  void finish() const;

  [[noreturn]] void fail(const std::string& key, const std::string& message) const;
  std::string path_of(const std::string& key) const { return path_ + "/" + key; }

 private:
  const nlohmann::json* get(const std::string& key, const nlohmann::json& fallback, const std::string& description);
  const nlohmann::json* value_;
  std::string file_, path_;
  ConfigReference* reference_;
  std::set<std::string> read_;
};

// Limits on every JSON document posemend reads (configs, model attributes, checkpoint states,
// stream lines, viewer documents).
struct JsonLimits {
  int max_depth = 256;  // nesting of arrays and objects; deeper is refused before nlohmann's
                        // recursive parser and destructor could overflow the stack
};

// Parses JSON text from `source` (a file name, or e.g. `stdin` with `line` > 0 for one line of a
// stream). Refused with an InputError at the offending line and column: syntax errors, nesting
// deeper than limits.max_depth, a duplicate key in an object (the JSON standard leaves its meaning
// open, and a config with two values for one key is a mistake), and a number that does not fit a
// double (1e400), which nlohmann would otherwise report without a location.
nlohmann::json parse_json_text(std::string_view text, const std::string& source, int line = 0,
                               const JsonLimits& limits = {});

// Reads and parses a JSON file with parse_json_text. Throws InputError.
nlohmann::json read_json_file(const std::string& path);

}  // namespace posemend
