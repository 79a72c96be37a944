#include "infer/default_model.h"

#include <cstdlib>
#include <system_error>

#include "core/error.h"

// The build's places (infer/CMakeLists.txt): the configured install folder of the model, the same
// folder relative to the installed executable's, and the source tree's models/ folder.
#ifndef POSEMEND_INSTALL_MODEL_DIR
#error "POSEMEND_INSTALL_MODEL_DIR is set by infer/CMakeLists.txt"
#endif

namespace posemend {

namespace {

// The running program's path, or empty where the system does not say (no /proc).
std::filesystem::path executable_path() {
  std::error_code ec;
  std::filesystem::path p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::filesystem::path() : p;
}

bool is_file(const std::filesystem::path& p) {
  std::error_code ec;
  return !p.empty() && std::filesystem::is_regular_file(p, ec);
}

}  // namespace

DefaultModelSearch default_model_search() {
  DefaultModelSearch s;
  if (const char* env = std::getenv(kDefaultModelEnv); env != nullptr) s.env_value = env;
  const std::filesystem::path exe = executable_path();
  if (!exe.empty()) s.installed.push_back(exe.parent_path() / POSEMEND_BIN_TO_MODEL_DIR / kDefaultModelFile);
  s.installed.push_back(std::filesystem::path(POSEMEND_INSTALL_MODEL_DIR) / kDefaultModelFile);
  s.source = std::filesystem::path(POSEMEND_SOURCE_MODEL_DIR) / kDefaultModelFile;
  return s;
}

DefaultModel resolve_default_model(const DefaultModelSearch& search) {
  if (!search.env_value.empty()) {
    std::error_code ec;
    if (!std::filesystem::exists(search.env_value, ec))
      throw InputError({search.env_value, 0, 0}, std::string("no such file (named by $") + kDefaultModelEnv +
                                                     "); unset it to use the default model, or give --model FILE");
    return {search.env_value, std::string("$") + kDefaultModelEnv};
  }
  std::string tried = std::string("$") + kDefaultModelEnv + " (unset)";
  for (const std::filesystem::path& p : search.installed) {
    if (is_file(p)) return {p.lexically_normal().string(), "installed"};
    tried += ", " + p.lexically_normal().string();
  }
  if (is_file(search.source)) return {search.source.string(), "source tree"};
  if (!search.source.empty()) tried += ", " + search.source.string();
  throw InputError({kDefaultModelFile, 0, 0}, "no default model found (looked at " + tried +
                                                  "); give --model FILE, set $" + kDefaultModelEnv +
                                                  ", or install it (cmake --install; scripts/train_default.sh makes it)");
}

DefaultModel default_model() { return resolve_default_model(default_model_search()); }

}  // namespace posemend
