// Shared by the libFuzzer targets of tests/fuzz (built with POSEMEND_FUZZ=ON, run by
// scripts/fuzz.sh). Each target feeds its input to one reader exactly as the command-line tool
// does. The only clean rejection is posemend::InputError (bad input, reported with its place);
// any other exception escapes the target, which libFuzzer reports as a crash with the input
// that caused it, as it does sanitizer reports, timeouts and out-of-memory.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "core/error.h"

namespace posemend::fuzz {

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Runs `f`; InputError is a clean rejection, everything else propagates (a finding).
template <typename F>
void rejecting_input_errors(F&& f) {
  try {
    f();
  } catch (const InputError&) {
  }
}

// A property that must hold for every accepted input (e.g. a written file reads back): aborts
// with the message, which libFuzzer reports as a crash.
inline void require(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz property violated: %s\n", what);
  std::abort();
}

// The deepest nesting of [ and { outside strings. Nesting deeper than kMaxJsonDepth overflows the
// stack of nlohmann's recursive parser: that finding (issue 15, a depth limit on every JSON
// parse) is handled by the JSON hardening, not here, so the JSON targets skip such inputs.
inline constexpr int kMaxJsonDepth = 400;
inline int json_nesting_depth(std::string_view s) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : s) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') deepest = std::max(deepest, ++depth);
    else if (c == ']' || c == '}') --depth;
  }
  return deepest;
}

// An environment variable or a default (the targets' fixed inputs: skeletons, mappings).
inline std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? std::string(v) : fallback;
}

}  // namespace posemend::fuzz
