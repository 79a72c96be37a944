// Where the CLI finds configs/ (skeleton mappings, default configs): $POSEMEND_CONFIGS, else the
// source tree's configs/ compiled in.
#pragma once

#include <cstdlib>
#include <string>

namespace posemend::cli {

inline std::string config_dir() {
  if (const char* env = std::getenv("POSEMEND_CONFIGS"); env != nullptr && *env != '\0') return env;
  return POSEMEND_CONFIG_DIR;
}

}  // namespace posemend::cli
