// The --config / --print-config handling shared by the commands that read a JSON config.
#pragma once

#include <cstdio>
#include <optional>
#include <string>

#include "cli/commands.h"
#include "core/json_config.h"

namespace posemend::cli {

// The config named by --config (nullopt: every default) and the name to use in its errors.
struct ConfigArg {
  std::optional<nlohmann::json> json;
  std::string file = "defaults";
  const nlohmann::json* get() const { return json ? &*json : nullptr; }
};

inline ConfigArg read_config_option(const Args& a) {
  ConfigArg c;
  if (a.has("--config")) {
    c.file = a.get("--config");
    c.json = read_json_file(c.file);
  }
  return c;
}

// Prints every key of a config reader (Reader(nullptr, file, &reference)) with its default and
// description, then the defaults as JSON.
template <typename Config>
int print_reference_config() {
  ConfigReference ref;
  Config::from_json(nullptr, "defaults", &ref);
  std::fputs(ref.describe().c_str(), stdout);
  std::printf("\n%s\n", ref.defaults().dump(2).c_str());
  return 0;
}

}  // namespace posemend::cli
