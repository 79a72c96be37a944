// The JSON configs: the file read as the CLI reads it (read_json_file), then as a train config,
// a prepare config and a sweep config (each through ConfigNode and its validators), as
// `train --config`, `prepare --config` and `sweep --config` do. The file sits alone in a
// private temporary folder, so a sweep's relative base_file finds nothing but itself.
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "fuzz/fuzz_common.h"
#include "train/prepare.h"
#include "train/sweep.h"
#include "train/trainer.h"

namespace {
std::string g_path;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  char dir[] = "/tmp/posemend-fuzz-config-XXXXXX";
  if (::mkdtemp(dir) == nullptr) std::abort();
  g_path = std::string(dir) + "/config.json";
  std::atexit([] { std::filesystem::remove_all(std::filesystem::path(g_path).parent_path()); });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  if (fuzz::json_nesting_depth(fuzz::as_text(data, size)) > fuzz::kMaxJsonDepth) return 0;
  std::FILE* f = std::fopen(g_path.c_str(), "wb");
  if (f == nullptr || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
  nlohmann::json j;
  try {
    j = read_json_file(g_path);
  } catch (const InputError&) {
    return 0;
  }
  fuzz::rejecting_input_errors([&] { (void)TrainConfig::from_json(&j, g_path); });
  fuzz::rejecting_input_errors([&] { (void)PrepareConfig::from_json(&j, g_path); });
  fuzz::rejecting_input_errors([&] { (void)SweepConfig::from_json(&j, g_path); });
  return 0;
}
