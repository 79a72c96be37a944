// Regression tests for the readers' defects that the fuzz targets (tests/fuzz, scripts/fuzz.sh)
// found or reach: each input here crashed, hung, allocated without bound or let an exception
// other than InputError escape before its fix. Each test names the target that reaches it.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "core/error.h"
#include "core/json_config.h"
#include "core/text.h"
#include "infer/model_file.h"
#include "infer/pose_json.h"
#include "support/test_support.h"
#include "train/sweep.h"

namespace test_fuzz_findings {

using namespace posemend;

namespace {

// A model file's objects in memory (what load_model reads from the HDF5 file).
class MemoryModelObjects final : public ModelObjects {
 public:
  std::map<std::string, std::string> attributes;
  std::map<std::string, std::vector<double>> datasets;

  bool has_attribute(const std::string& name) const override { return attributes.count(name) != 0; }
  std::string string_attribute(const std::string& name) const override { return at(attributes, name); }
  std::int64_t int_attribute(const std::string& name) const override { return std::stoll(at(attributes, name)); }
  bool exists(const std::string& d) const override { return datasets.count(d) != 0; }
  std::vector<float> read_float(const std::string& d) const override { return as<float>(d); }
  std::vector<double> read_double(const std::string& d) const override { return as<double>(d); }
  std::vector<std::int32_t> read_int32(const std::string& d) const override { return as<std::int32_t>(d); }

 private:
  template <typename M>
  static const typename M::mapped_type& at(const M& m, const std::string& name) {
    const auto it = m.find(name);
    if (it == m.end()) throw InputError({"memory.h5", 0, 0}, "object '" + name + "': missing");
    return it->second;
  }
  template <typename T>
  std::vector<T> as(const std::string& d) const {
    const auto& v = at(datasets, d);
    return std::vector<T>(v.begin(), v.end());
  }
};

// A valid plain model 112 -> 2 -> 112 (no z-score) with a metrics table.
MemoryModelObjects small_model() {
  MemoryModelObjects o;
  o.attributes = {{"format", "posemend-model"},
                  {"format_version", "1"},
                  {"feature_layout_version", std::to_string(kFeatureLayoutVersion)},
                  {"architecture", R"({"kind":"simple","width":2,"blocks":1,"zscore":false})"},
                  {"pipeline", "{}"},
                  {"training", "{}"}};
  o.datasets["/params"] = std::vector<double>(112 * 2 + 2 + 2 * 112 + 112, 0.01);
  for (const char* m : {"/metrics/train_loss", "/metrics/val_loss", "/metrics/lr", "/metrics/seconds"}) o.datasets[m] = {0.5, 0.4};
  o.datasets["/metrics/epoch"] = {1, 2};
  return o;
}

}  // namespace

TEST(FuzzFindings, SmallModelLoadsFromMemory) {
  const ModelFile m = load_model(small_model(), "memory.h5");
  EXPECT_EQ(m.model.parameter_count(), 112 * 2 + 2 + 2 * 112 + 112);
  EXPECT_EQ(m.metrics.size(), 2u);
}

// fuzz_model (seen in the code, reproduced with a fuzz_model input): a /metrics/* dataset
// shorter than /metrics/epoch was read past its end.
TEST(FuzzFindings, ModelMetricsOfUnequalLengthsAreAnError) {
  MemoryModelObjects o = small_model();
  o.datasets["/metrics/lr"] = {0.001};
  try {
    load_model(o, "memory.h5");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "memory.h5: error: object '/metrics/lr': 1 values, /metrics/epoch has 2");
  }
}

// fuzz_model (seen in the code, reproduced with a fuzz_model input): an architecture attribute
// of a few bytes (the largest widths and depths the config allows) made the loader allocate its
// ~1.7 PB of parameters before comparing their count with /params: std::bad_alloc instead of a
// located error.
TEST(FuzzFindings, HugeArchitectureIsRefusedBeforeAllocating) {
  MemoryModelObjects o = small_model();
  o.attributes["architecture"] = R"({"kind":"resnet","width":65536,"blocks":1000,"layers_per_block":100})";
  try {
    load_model(o, "memory.h5");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "memory.h5: error: object '/params': 562 values, the architecture needs 429503297945712");
  }
}

// fuzz_config (issue 15): a file name that is a directory (a sweep's base_file ".";
// `convert x.bvh` with a folder named x.bvh) gave a bare std::bad_alloc: the directory's size
// reads as ~2^63.
TEST(FuzzFindings, ReadingADirectoryIsALocatedError) {
  const test::TempDir tmp("fuzz_dir");
  const std::string dir = tmp / "x.bvh";
  std::filesystem::create_directories(dir);
  try {
    (void)read_text_file(dir);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), dir + ": error: is a directory, expected a file");
  }
}

// A JSON number beyond a double (1e400, found by fuzz_stream and fuzz_config) and a sweep grid
// too large to expand are pinned in test_json_limits.cpp and test_sweep.cpp.

}  // namespace test_fuzz_findings
