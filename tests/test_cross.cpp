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
// The tools come from `scripts/setup.sh --cross` (scripts/test.sh installs them); without them the
// test skips, naming them (with one platform's tools only, that platform runs and the other is
// named in the output).
// One test runs both platforms side by side, each build on its share of the cores, so that the two
// compilers keep both cores busy through each other's serial steps (configure, the last
// translation unit, the link, installing, the consumer, wine's first start, which runs while the
// DLL compiles). Its cost is measured in the README (*Windows and aarch64 builds*).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <future>
#include <iostream>
#include <string>
#include <thread>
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
  std::string prepare;     // a command to run while the library compiles ("" for none)
};

// "" when every program is found, else the first missing one and its packages.
std::string missing_tools(const Platform& p) {
  std::string out;
  for (const std::string& program : p.programs)
    if (run_command("command -v " + program, &out) != 0)
      return program + " not found (Debian: " + p.packages + "; scripts/setup.sh --cross installs them)";
  return "";
}

// What one platform's run gave: an error (the failed command and its output) or the values.
struct Outcome {
  std::string error;
  std::vector<double> values;
  double seconds = 0;
};

// Runs cmd (its output into *output); on failure records it with its output in o.error. No gtest
// assertions: this runs on a thread of its own.
bool step(const std::string& cmd, Outcome& o, std::string* output = nullptr) {
  std::string out;
  const bool ok = run_command(cmd, &out) == 0;
  if (!ok) o.error = cmd + "\n" + out;
  if (output != nullptr) *output = out;
  return ok;
}

// The cross libraries are compiled at -O1, not Release's -O3: the test asks whether the code builds
// and computes the same values on those platforms, and it is the longest test of the suite (its
// compiles are its whole cost). Measured cold, user+sys CPU seconds of the library's build, -j2:
// mingw-w64 122 -> 100, aarch64 97 -> 76. The README (*Windows and aarch64 builds*) builds the shipped -O3 ones.
const std::string kCrossOptimisation = " '-DCMAKE_CXX_FLAGS_RELEASE=-O1 -DNDEBUG' '-DCMAKE_C_FLAGS_RELEASE=-O1 -DNDEBUG'";

// Configures and builds libposemend for the platform in `build` on `jobs` jobs, installs it in
// dir/target/prefix, builds the consumer against it and runs it on the model.
Outcome run_platform(const Platform& p, const std::string& build, const std::string& dir, const std::string& model, int jobs) {
  const auto t0 = std::chrono::steady_clock::now();
  Outcome o;
  std::future<int> prepared;
  if (!p.prepare.empty()) prepared = std::async(std::launch::async, [&] { return run_command(p.prepare, nullptr); });
  const std::string cmake = shell_quote(POSEMEND_CMAKE_COMMAND);
  const std::string toolchain = "-DCMAKE_TOOLCHAIN_FILE=" + shell_quote(test::source_dir() + "/cmake/toolchains/" + p.toolchain + ".cmake");
  std::string out, extra;
  if (run_command("command -v ninja", &out) == 0) extra += " -G Ninja";
  if (run_command("command -v ccache", &out) == 0) extra += " -DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache";
  const std::string prefix = dir + "/target/prefix", consumer_build = dir + "/target/consumer-build";
  const std::string consumer = consumer_build + "/consumer" + p.exe_suffix, values = dir + "/values.txt";
  const bool ok =
      step(cmake + " -S " + shell_quote(test::source_dir()) + " -B " + shell_quote(build) + extra + " " + toolchain +
               " -DCMAKE_BUILD_TYPE=Release -DPOSEMEND_RUNTIME_ONLY=ON -DPOSEMEND_UNITY=ON" + kCrossOptimisation,
           o) &&
      step(cmake + " --build " + shell_quote(build) + " --target posemend_shared --parallel " + std::to_string(jobs), o) &&
      step(cmake + " --install " + shell_quote(build) + " --prefix " + shell_quote(prefix), o) &&
      step(cmake + " -S " + shell_quote(test::source_dir() + "/tests/capi/consumer") + " -B " + shell_quote(consumer_build) +
               " -DCMAKE_PREFIX_PATH=" + shell_quote(prefix) + " " + toolchain + " -DCMAKE_BUILD_TYPE=Release",
           o) &&
      step(cmake + " --build " + shell_quote(consumer_build), o);
  if (prepared.valid()) prepared.wait();
  if (ok && !p.dll.empty()) {
    std::error_code ec;
    std::filesystem::copy_file(prefix + "/" + p.dll, consumer_build + "/" + std::filesystem::path(p.dll).filename().string(), ec);
    if (ec) o.error = "copying " + p.dll + " beside the consumer: " + ec.message();
  }
  const std::string run = p.runner + " " + shell_quote(consumer) + " " + shell_quote(model) + " " + shell_quote(values);
  if (ok && o.error.empty() && step(run, o, &out)) {
    if (out.find("consumer ok: 30 frames streamed") == std::string::npos) o.error = run + "\n" + out;
    else o.values = test::read_consumer_values(values);
  }
  o.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return o;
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

TEST(CrossBuild, WindowsDllAndAarch64LibraryRunTheCConsumer) {
  POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS();
  if (!std::string(POSEMEND_SANITIZER_PRELOAD).empty()) GTEST_SKIP() << "sanitizer build: the host consumer runs in the release build";
  // Windows: the DLL beside the program (where Windows looks first); a wine prefix of the test's
  // own, so that nothing is written to the user's ~/.wine, created while the DLL compiles (without
  // the Mono and Gecko add-ons, which it would offer to download), and its server stopped at the end.
  const test::TempDir wine("cross-wine");
  const std::string env = "WINEPREFIX=" + shell_quote(wine.path()) + " WINEARCH=win64 WINEDEBUG=-all WINEDLLOVERRIDES='mscoree,mshtml=' ";
  struct ServerStop {
    std::string env;
    // Only where wine is installed: a skipped test has no server to stop.
    ~ServerStop() {
      if (run_command("command -v wineserver >/dev/null", nullptr) == 0) run_command(env + "wineserver -k", nullptr);
    }
  } stop{env};
  const std::vector<Platform> platforms = {
      {"Windows x86-64 (mingw-w64, wine)", "x86_64-w64-mingw32",
       {"x86_64-w64-mingw32-gcc-posix", "x86_64-w64-mingw32-g++-posix", "wine", "wineboot", "wineserver"},
       "apt-get install g++-mingw-w64-x86-64-posix wine wine64", ".exe", env + "wine", "bin/posemend.dll", env + "wineboot -i"},
      {"Linux aarch64 (gcc-aarch64-linux-gnu, qemu-user)", "aarch64-linux-gnu",
       {"aarch64-linux-gnu-gcc", "aarch64-linux-gnu-g++", "qemu-aarch64"}, "apt-get install g++-aarch64-linux-gnu qemu-user", "",
       "qemu-aarch64 -L /usr/aarch64-linux-gnu", "", ""}};
  std::vector<Platform> present;
  std::string missing;
  for (const Platform& p : platforms) {
    if (const std::string m = missing_tools(p); m.empty()) present.push_back(p);
    else missing += (missing.empty() ? "" : "; ") + p.name + ": " + m;
  }
  if (present.empty()) GTEST_SKIP() << missing;
  if (!missing.empty()) std::cout << "not run: " << missing << "\n";

  const test::TempDir tmp("cross");
  const std::string model = tmp / "model.pmd";
  write_artifact(model, test::fitted_resnet_file(test::walking_figure(40), 64, 7, 3), ArtifactPrecision::kFp32);
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = std::max(1, cores / static_cast<int>(present.size()));
  std::vector<std::future<Outcome>> running;
  for (const Platform& p : present) {
    // The library's build folder lives in this build's folder and is kept: a second run rebuilds
    // only what changed, and its compiles have stable paths, which ccache needs to find them (a
    // fresh temporary folder per run missed it every time).
    const std::string build = std::string(POSEMEND_CAPI_BUILD_DIR) + "/cross/" + p.toolchain, dir = tmp / p.toolchain;
    running.push_back(std::async(std::launch::async, [&p, build, dir, &model, jobs] { return run_platform(p, build, dir, model, jobs); }));
  }
  const std::vector<double> here = host_values(tmp / "host", model);
  ASSERT_EQ(here.size(), 30u * 17u * 7u);
  for (std::size_t i = 0; i < present.size(); ++i) {
    const Outcome o = running[i].get();
    const Platform& p = present[i];
    EXPECT_TRUE(o.error.empty()) << p.name << ": " << o.error;
    if (!o.error.empty()) continue;
    ASSERT_EQ(o.values.size(), here.size()) << p.name;
    double worst = 0;
    for (std::size_t v = 0; v < here.size(); ++v) worst = std::max(worst, std::abs(o.values[v] - here[v]));
    EXPECT_LE(worst, 1e-5) << p.name;
    std::cout << p.name << ": " << here.size() << " streamed values, largest difference from this build " << worst << "; built and run in "
              << o.seconds << " s on " << jobs << " jobs\n";
  }
}

}  // namespace
}  // namespace posemend::test_cross
