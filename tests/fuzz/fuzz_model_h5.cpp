// The raw bytes of a model file through load_model(path): mostly libhdf5's own parser, whose
// crashes are not posemend's to fix. scripts/fuzz.sh runs it only with --h5 and does not count
// its findings; fuzz_model is the model file's target.
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include "fuzz/fuzz_common.h"
#include "infer/model_file.h"

namespace {
std::string g_path;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  char dir[] = "/tmp/posemend-fuzz-h5-XXXXXX";
  if (::mkdtemp(dir) == nullptr) std::abort();
  g_path = std::string(dir) + "/model.h5";
  std::atexit([] { std::filesystem::remove_all(std::filesystem::path(g_path).parent_path()); });
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  std::FILE* f = std::fopen(g_path.c_str(), "wb");
  if (f == nullptr || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
  fuzz::rejecting_input_errors([&] { (void)load_model(g_path); });
  return 0;
}
