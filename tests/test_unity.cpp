// The Unity package (infer/unity, installed by `cmake --install`): its UPM layout, its C# compiled
// with mcs (the sample MonoBehaviour against tests/unity/UnityEngineStubs.cs), and its
// RecordedSkeleton reader run under Mono with the installed library, on a CSV posemend wrote.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "infer/model_file.h"
#include "mocap/motion_source.h"
#include "core/text.h"
#include "support/test_models.h"
#include "support/sanitizers.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

namespace test_unity {

using namespace posemend;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

class UnityPackage : public ::testing::Test {
 protected:
  void SetUp() override {
    POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS();
#if POSEMEND_TEST_ASAN
    GTEST_SKIP() << "GCC sanitizer build: mono would need the sanitizer runtimes preloaded (test_capi does that); this test runs in the release build";
#endif
    std::string out;
    if (test::run_command("command -v mcs && command -v mono", &out) != 0)
      GTEST_SKIP() << "mcs or mono not found (Debian: apt-get install mono-mcs mono-runtime)";
    dir_ = test::temp_dir("unity");
    const std::string prefix = dir_ + "/prefix";
    ASSERT_EQ(test::run_command(q(POSEMEND_CMAKE_COMMAND) + " --install " + q(POSEMEND_UNITY_BUILD_DIR) + " --prefix " + q(prefix), &out), 0)
        << out;
    package_ = prefix + "/" + POSEMEND_UNITY_PACKAGE;
  }
  void TearDown() override {
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }
  std::string dir_, package_;
};

}  // namespace

TEST_F(UnityPackage, InstallsTheUpmLayout) {
  for (const char* f : {"package.json", "Runtime/Posemend.cs", "Runtime/RecordedSkeleton.cs", "Runtime/Posemend.Runtime.asmdef",
                        "Samples~/RecordedSkeleton/RecordedSkeletonPlayer.cs", "Samples~/RecordedSkeleton/Posemend.Samples.asmdef",
                        "Documentation~/index.md", "Plugins/Linux/x86_64/libposemend.so"})
    EXPECT_TRUE(std::filesystem::is_regular_file(package_ + "/" + f)) << f;
  // The binding is the repository's one, copied at install time.
  EXPECT_EQ(read_text_file(package_ + "/Runtime/Posemend.cs"), read_text_file(test::source_dir() + "/infer/Posemend.cs"));
  EXPECT_NE(read_text_file(package_ + "/package.json").find("\"name\": \"com.posemend.denoiser\""), std::string::npos);
}

TEST_F(UnityPackage, SampleCompilesAndTheReaderRunsWithTheLibrary) {
  std::string out;
  const std::string runtime = q(package_ + "/Runtime/Posemend.cs") + " " + q(package_ + "/Runtime/RecordedSkeleton.cs");
  // The sample MonoBehaviour, against the UnityEngine stubs.
  ASSERT_EQ(test::run_command("mcs -nologo -warnaserror -target:library -out:" + q(dir_ + "/Sample.dll") + " " + runtime + " " +
                                  q(test::source_dir() + "/tests/unity/UnityEngineStubs.cs") + " " +
                                  q(package_ + "/Samples~/RecordedSkeleton/RecordedSkeletonPlayer.cs"), &out), 0)
      << out;
  // A recording written by posemend (the Kinect v2 fixture, native convention) and a model.
  const std::string csv = dir_ + "/walk.csv";
  ASSERT_EQ(test::run_command(test::posemend_binary() + " convert " + q(test::test_data("sensors/kinect_v2.txt")) +
                                  " --layout kinect-v2 --convention native --out " + q(csv), &out), 0)
      << out;
  // The model as a Unity user gets it: a trained model file exported to the deployment artifact
  // the plug-in opens (it reads no HDF5).
  const std::string h5 = dir_ + "/model.h5", model = dir_ + "/model.pmd";
  save_model(h5, test::fitted_resnet_file(test::walking_figure(60, 30, 0), 64, 7, 3));
  ASSERT_EQ(test::run_command(test::posemend_binary() + " export " + q(h5) + " --out " + q(model), &out), 0) << out;
  const std::string exe = dir_ + "/Test.exe";
  ASSERT_EQ(test::run_command("mcs -nologo -warnaserror -out:" + q(exe) + " " + runtime + " " +
                                  q(test::source_dir() + "/tests/unity/RecordedSkeletonTest.cs"), &out), 0)
      << out;
  ASSERT_EQ(test::run_command("LD_LIBRARY_PATH=" + q(package_ + "/Plugins/Linux/x86_64") + " mono " + q(exe) + " " + q(model) + " " +
                                  q(csv), &out), 0)
      << out;
  EXPECT_NE(out.find("frames 3 fps 30\n"), std::string::npos) << out;
  // The fixture's left shoulder is at (0.2, 0.5, -2.5) in the internal frame: Unity's mirrors x.
  EXPECT_NE(out.find("left_shoulder -0.2 0.5 -2.5 1\n"), std::string::npos) << out;
  EXPECT_NE(out.find("pushed 3 waist "), std::string::npos) << out;
  EXPECT_NE(out.find("error bad.csv:2: unknown joint 'hips'"), std::string::npos) << out;
}

}  // namespace test_unity
