// The engines' library on other platforms (issue 14 item 1): libposemend cross-built with
// Debian's compilers (cmake/toolchains, -DPOSEMEND_RUNTIME_ONLY=ON: the runtime alone, no HDF5
// and no OpenMP), the C consumer of tests/capi/consumer cross-built against the installed
// result, and run where the host can run it:
//  - a Windows DLL (mingw-w64) under wine;
//  - an aarch64 Linux library (gcc-aarch64-linux-gnu) under qemu-aarch64.
// The consumer streams the same 30 frames through a model written here; every streamed value
// (30 frames x 17 joints x position and rotation) agrees with this build's within 1e-5 (metres,
// or unit-quaternion components). The builds differ only in rounding: aarch64 runs the portable
// kernels (nn/kernels.h) and contracts a*b+c into fused multiply-adds where x86-64 does not,
// Windows runs the kernels this CPU selects; the network's outputs then differ by ~1e-6
// relative (tests/test_nn_dispatch.cpp), far inside the bound.
// The tools come from `scripts/setup.sh --cross`; without them each test skips, naming them.
// Each test configures and builds the runtime for its platform (1-3 minutes on 2 cores, less
// with ccache).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "infer/artifact.h"
#include "support/c_consumer.h"
#include "support/test_models.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

namespace posemend::test_cross {
namespace {

using test::run_command;

using test::shell_quote;

struct Platform {
  std::string name;        // for messages
  std::string toolchain;   // cmake/toolchains/<toolchain>.cmake
  std::vector<std::string> programs;  // what must be on PATH
  std::string packages;    // the Debian packages that bring them
  std::string exe_suffix;
  std::string runner;      // the command line prefix that runs the consumer
  std::string dll;         // a library to copy beside the consumer (Windows looks there first)
};

// Skips (returns the message) unless every program is found.
std::string missing_tools(const Platform& p) {
  std::string out;
  for (const std::string& program : p.programs)
    if (run_command("command -v " + program, &out) != 0)
      return program + " not found (Debian: " + p.packages + "; scripts/setup.sh --cross installs them)";
  return "";
}

// Configures and builds libposemend for the platform in dir/build; "" on failure (recorded).
std::string cross_build(const Platform& p, const std::string& dir) {
  const std::string cmake = POSEMEND_CMAKE_COMMAND, build = dir + "/build";
  std::string out, extra;
  if (run_command("command -v ninja", &out) == 0) extra += " -G Ninja";
  if (run_command("command -v ccache", &out) == 0) extra += " -DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache";
  const std::string configure = shell_quote(cmake) + " -S " + shell_quote(test::source_dir()) + " -B " + shell_quote(build) + extra +
                                " -DCMAKE_TOOLCHAIN_FILE=" + shell_quote(test::source_dir() + "/cmake/toolchains/" + p.toolchain + ".cmake") +
                                " -DCMAKE_BUILD_TYPE=Release -DPOSEMEND_RUNTIME_ONLY=ON -DPOSEMEND_OPENMP=OFF -DPOSEMEND_UNITY=ON";
  EXPECT_EQ(run_command(configure, &out), 0) << configure << "\n" << out;
  if (::testing::Test::HasFailure()) return "";
  EXPECT_EQ(run_command(shell_quote(cmake) + " --build " + shell_quote(build) + " --target posemend_shared", &out), 0) << out;
  return ::testing::Test::HasFailure() ? "" : build;
}

// This build's consumer on the same model: the reference values.
std::vector<double> host_values(const std::string& dir, const std::string& model) {
  const std::string consumer = test::build_c_consumer(
      {POSEMEND_CMAKE_COMMAND, POSEMEND_CAPI_BUILD_DIR, dir, "-DCMAKE_C_COMPILER=" + shell_quote(POSEMEND_C_COMPILER), ""});
  std::string out;
  if (consumer.empty()) return {};
  EXPECT_EQ(run_command(shell_quote(consumer) + " " + shell_quote(model) + " " + shell_quote(dir + "/values.txt"), &out), 0) << out;
  return ::testing::Test::HasFailure() ? std::vector<double>{} : test::read_consumer_values(dir + "/values.txt");
}

void run_on(const Platform& p) {
  POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS();
  if (!std::string(POSEMEND_SANITIZER_PRELOAD).empty()) GTEST_SKIP() << "sanitizer build: the host consumer runs in the release build";
  if (const std::string missing = missing_tools(p); !missing.empty()) GTEST_SKIP() << p.name << ": " << missing;
  const test::TempDir tmp("cross-" + p.toolchain);
  const std::string model = tmp / "model.pmd";
  write_artifact(model, test::fitted_resnet_file(test::walking_figure(40), 64, 7, 3), ArtifactPrecision::kFp32);
  const std::vector<double> here = host_values(tmp / "host", model);
  ASSERT_EQ(here.size(), 30u * 17u * 7u);

  const std::string build = cross_build(p, tmp.path());
  ASSERT_FALSE(build.empty());
  const std::string consumer = test::build_c_consumer(
      {POSEMEND_CMAKE_COMMAND, build, tmp / "target", "-DCMAKE_TOOLCHAIN_FILE=" + shell_quote(test::source_dir() + "/cmake/toolchains/" + p.toolchain + ".cmake"),
       p.exe_suffix});
  ASSERT_FALSE(consumer.empty());
  if (!p.dll.empty())
    std::filesystem::copy_file(tmp / ("target/prefix/" + p.dll), std::filesystem::path(consumer).parent_path() / std::filesystem::path(p.dll).filename());
  std::string out;
  const std::string values = tmp / "target-values.txt";
  const std::string cmd = p.runner + " " + shell_quote(consumer) + " " + shell_quote(model) + " " + shell_quote(values);
  ASSERT_EQ(run_command(cmd, &out), 0) << cmd << "\n" << out;
  EXPECT_NE(out.find("consumer ok: 30 frames streamed"), std::string::npos) << out;
  const std::vector<double> there = test::read_consumer_values(values);
  ASSERT_EQ(there.size(), here.size());
  double worst = 0;
  for (std::size_t i = 0; i < here.size(); ++i) worst = std::max(worst, std::abs(there[i] - here[i]));
  EXPECT_LE(worst, 1e-5) << p.name;
  std::cout << p.name << ": " << here.size() << " streamed values, largest difference from this build " << worst << "\n";
}

// Windows: the DLL beside the program (where Windows looks first); a wine prefix of the test's
// own, so that nothing is written to the user's ~/.wine, and its server stopped at the end.
TEST(CrossBuild, WindowsDllRunsTheCConsumerUnderWine) {
  const test::TempDir wine("cross-wine");
  const std::string env = "WINEPREFIX=" + shell_quote(wine.path()) + " WINEARCH=win64 WINEDEBUG=-all ";
  struct ServerStop {
    std::string env;
    // Only where wine is installed: a skipped test has no server to stop.
    ~ServerStop() {
      if (run_command("command -v wineserver >/dev/null", nullptr) == 0) run_command(env + "wineserver -k", nullptr);
    }
  } stop{env};
  run_on({"Windows x86-64 (mingw-w64, wine)", "x86_64-w64-mingw32",
          {"x86_64-w64-mingw32-gcc-posix", "x86_64-w64-mingw32-g++-posix", "wine", "wineserver"},
          "apt-get install g++-mingw-w64-x86-64-posix wine wine64", ".exe", env + "wine", "bin/posemend.dll"});
}

TEST(CrossBuild, Aarch64LibraryRunsTheCConsumerUnderQemu) {
  run_on({"Linux aarch64 (gcc-aarch64-linux-gnu, qemu-user)", "aarch64-linux-gnu",
          {"aarch64-linux-gnu-gcc", "aarch64-linux-gnu-g++", "qemu-aarch64"},
          "apt-get install g++-aarch64-linux-gnu qemu-user", "", "qemu-aarch64 -L /usr/aarch64-linux-gnu", ""});
}

}  // namespace
}  // namespace posemend::test_cross
