#include "support/c_consumer.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>

#include "core/text.h"
#include "support/test_support.h"

namespace posemend::test {

namespace {
}  // namespace

std::string build_c_consumer(const ConsumerBuild& b) {
  const std::string prefix = b.dir + "/prefix", build = b.dir + "/consumer-build";
  std::string out;
  EXPECT_EQ(run_command(shell_quote(b.cmake) + " --install " + shell_quote(b.library_build) + " --prefix " + shell_quote(prefix), &out), 0) << out;
  EXPECT_TRUE(std::filesystem::exists(prefix + "/include/posemend.h")) << out;
  const std::string consumer = source_dir() + "/tests/capi/consumer";
  EXPECT_EQ(run_command(shell_quote(b.cmake) + " -S " + shell_quote(consumer) + " -B " + shell_quote(build) + " -DCMAKE_PREFIX_PATH=" + shell_quote(prefix) + " " +
                            b.compiler_args + " -DCMAKE_BUILD_TYPE=Release",
                        &out),
            0)
      << out;
  EXPECT_EQ(run_command(shell_quote(b.cmake) + " --build " + shell_quote(build), &out), 0) << out;
  if (::testing::Test::HasFailure()) return "";
  return build + "/consumer" + b.exe_suffix;
}

double consumer_checksum(const std::string& output) {
  const std::string key = "consumer positions sum ";
  const auto at = output.find(key);
  return at == std::string::npos ? std::nan("") : std::stod(output.substr(at + key.size()));
}

std::vector<double> read_consumer_values(const std::string& path) {
  std::istringstream in(read_text_file(path));
  std::vector<double> values;
  double v = 0;
  while (in >> v) values.push_back(v);
  return values;
}

}  // namespace posemend::test
