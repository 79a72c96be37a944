// The command table of the posemend tool and the small argument parser the commands share.
#pragma once

#include <cstdio>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace posemend::cli {

// Bad command-line usage: printed with a pointer to --help, exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);  // argv[0] is the command name
};

const Command* find_command(const std::string& name);
void print_usage(std::FILE* out);
// " (did you mean X?)" for the entry of `known` closest to a mistyped `name` (at most two edits,
// or the only entry `name` is a prefix of), else "".
std::string did_you_mean(const std::string& name, const std::vector<std::string>& known);
// "unknown command 'NAME'" with a suggestion among the commands.
std::string unknown_command_message(const std::string& name);

// The extension of `path` in lower case, with its dot (".csv"), or "" (how an output's format is
// told from its name).
std::string lower_extension(const std::string& path);

// Parses `--key value`, `--flag` and positional arguments against a declared option set.
// Unknown options are a UsageError.
class Args {
 public:
  // value_options take a value; flag_options do not. multi_options take one or more values
  // up to the next option.
  Args(int argc, char** argv, std::vector<std::string> value_options, std::vector<std::string> flag_options,
       std::vector<std::string> multi_options = {});
  bool has(const std::string& key) const;
  std::string get(const std::string& key, const std::string& fallback = "") const;
  std::string required(const std::string& key) const;
  // A finite number (locale-free; nan, inf and trailing text are UsageErrors naming the option).
  double get_double(const std::string& key, double fallback) const;
  // The same within [lo, hi]; `unit` names the unit in the message ("Hz").
  double get_double(const std::string& key, double fallback, double lo, double hi, const char* unit) const;
  // A decimal integer that fits a long (overflow is a UsageError).
  long get_int(const std::string& key, long fallback) const;
  // The same within [lo, hi].
  long get_int(const std::string& key, long fallback, long lo, long hi) const;
  // The options every motion-reading command shares, with their plausible ranges
  // (mocap/limits.h): --fps (Hz) and --bvh-units (metres per BVH unit).
  double fps(double fallback) const;
  double bvh_units(double fallback) const;
  const std::vector<std::string>& values(const std::string& key) const;
  const std::vector<std::string>& positional() const { return positional_; }
  bool help() const { return has("--help"); }

 private:
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positional_;
};

}  // namespace posemend::cli
