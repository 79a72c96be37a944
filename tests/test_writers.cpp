// Writers that clean up after themselves: an HDF5 file that cannot be written is a located
// error and is never renamed into place (a full disk, simulated with RLIMIT_FSIZE, which needs
// no root); a full standard output is an error; absurd command-line numbers are usage errors.
#include <gtest/gtest.h>

#include <sys/resource.h>

#include <csignal>
#include <filesystem>
#include <string>
#include <vector>

#include <fstream>

#include <nlohmann/json.hpp>

#include "core/h5.h"
#include "train/report.h"
#include "core/error.h"
#include "core/text.h"
#include "support/test_support.h"

namespace test_writers {

using namespace posemend;
namespace fs = std::filesystem;

namespace {

// Limits the size of any file this process writes while in scope (writes past it fail with
// EFBIG, as on a full disk with ENOSPC).
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    std::signal(SIGXFSZ, SIG_IGN);
    getrlimit(RLIMIT_FSIZE, &saved_);
    rlimit r = saved_;
    r.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &r);
  }
  ~FileSizeLimit() { setrlimit(RLIMIT_FSIZE, &saved_); }

 private:
  rlimit saved_{};
};

std::string posemend_cmd(const std::string& args) { return test::posemend_binary() + " " + args + " 2>&1"; }

}  // namespace

TEST(H5Writer, CloseReportsAFullDiskAndTheFileIsNotLeftOpen) {
  const std::string dir = test::temp_dir("writers_h5");
  const std::string path = dir + "/big.h5";
  const std::vector<float> data(1 << 18, 1.5f);  // 1 MB
  std::string message = "no error";
  {
    FileSizeLimit limit(64 << 10);
    try {
      h5::File f = h5::File::create(path);
      f.write("/x", data, {data.size()});
      f.close();
    } catch (const InputError& e) {
      message = e.what();
    }
  }
  EXPECT_EQ(message.rfind(path + ": error: ", 0), 0u) << message;
  EXPECT_NE(message.find("File too large"), std::string::npos) << message;
  // The library holds nothing of it: the same path can be written again, and reads back.
  {
    h5::File f = h5::File::create(path);
    f.write("/x", data, {data.size()});
    f.close();
  }
  EXPECT_EQ(h5::File::open_read(path).read_float("/x"), data);
  fs::remove_all(dir);
}

TEST(H5Writer, PrepareOnAFullDiskFailsCleanlyWithoutRenaming) {
  POSEMEND_REQUIRE_SHARED(subject, "data/cmu/subjects/02");
  const std::string dir = test::temp_dir("writers_prepare");
  fs::create_directories(dir + "/cmu/subjects/02");
  for (const char* f : {"02.asf", "02_01.amc", "02_02.amc"}) fs::create_symlink(subject + "/" + f, dir + "/cmu/subjects/02/" + f);
  std::string out;
  // bash's ulimit -f counts 1024-byte blocks; SIGXFSZ ignored makes the writes fail with EFBIG.
  const int status = test::run_command("bash -c 'ulimit -f 64; trap \"\" XFSZ; exec " + test::posemend_binary() + " prepare --cmu " + dir +
                                           "/cmu --out " + dir + "/p.h5' 2>&1",
                                       &out);
  EXPECT_EQ(status, 1) << out;  // not 139 (a segfault at exit) nor 0
  EXPECT_NE(out.find("error: "), std::string::npos) << out;
  EXPECT_NE(out.find("File too large"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/p.h5")) << "a failed file was renamed into place";
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path();
  fs::remove_all(dir);
}

TEST(StdoutWriter, AFullStandardOutputIsAnError) {
  std::string out;
  EXPECT_EQ(test::run_command("(" + test::posemend_binary() + " version >/dev/full)", &out), 1) << out;
  EXPECT_NE(out.find("error: writing to standard output failed: No space left on device"), std::string::npos) << out;
  EXPECT_EQ(test::run_command("(" + test::posemend_binary() + " convert --help >/dev/full)", &out), 1) << out;
  EXPECT_EQ(test::run_command("(" + test::posemend_binary() + " version >/dev/null)", &out), 0) << out;
}

TEST(CliOptions, AbsurdNumbersAreUsageErrors) {
  const std::string asf = test::test_data("asf/tiny.asf"), amc = test::test_data("asf/tiny.amc");
  const std::string dir = test::temp_dir("writers_cli");
  struct Case {
    std::string args, expected;
  };
  const std::vector<Case> cases = {
      {"convert " + asf + " " + amc + " --out " + dir + "/o.csv --fps 1e9", "--fps: value 1e+09 is not plausible (expected 0.1 to 10000 Hz)"},
      {"convert " + asf + " " + amc + " --out " + dir + "/o.csv --fps nan", "--fps: 'nan' is not finite, expected a finite number"},
      {"convert x.bvh --out " + dir + "/o.csv --bvh-units nan", "--bvh-units: 'nan' is not finite, expected a finite number"},
      {"convert x.bvh --out " + dir + "/o.csv --bvh-units 1e308", "--bvh-units: value 1e+308 is not plausible"},
      {"denoise --model m.h5 x.csv --out " + dir + "/o.csv --sg-window 1000001",
       "--sg-window/--sg-order: Savitzky-Golay: window length 1000001 is not plausible, expected at most 1001 samples"},
      {"denoise --model m.h5 x.csv --out " + dir + "/o.csv --min-cutoff inf", "--min-cutoff: 'inf' is not finite"},
      {"denoise --model m.h5 x.csv --out " + dir + "/o.csv --corrupt both --seed 99999999999999999999999", "--seed: '99999999999999999999999' is out of range"},
      {"evaluate --models m.h5 --data d.h5 --sg-window 1000001",
       "--sg-window/--sg-order: Savitzky-Golay: window length 1000001 is not plausible, expected at most 1001 samples"},
      // Every numeric option has its range (mocap/limits.h), checked before any file is read.
      {"stream --model m.h5 --fps -1", "--fps: value -1 is not plausible (expected 0.1 to 10000 Hz)"},
      {"fit-noise x --out " + dir + "/n.json --fps 1e9", "--fps: value 1e+09 is not plausible"},
      {"inspect x --fps 0", "--fps: value 0 is not plausible"},
      {"fit-noise x --out " + dir + "/n.json --seed -3", "--seed: -3 is out of range, expected 0 to 9007199254740992"},
      {"denoise --model m.h5 x.csv --out " + dir + "/o.csv --corrupt both --seed -1", "--seed: -1 is out of range"},
      {"sweep --config s.json --jobs 0", "--jobs: 0 is out of range, expected 1 to 256"},
      {"sweep --config s.json --threads 5000", "--threads: 5000 is out of range, expected 0 to 1024"},
      {"train --config c.json --data d.h5 --out " + dir + "/run --threads -2", "--threads: -2 is out of range, expected 0 to 1024"},
      {"view x.json --port 65536", "--port: 65536 is out of range, expected 0 to 65535"},
  };
  for (const Case& c : cases) {
    std::string out;
    EXPECT_EQ(test::run_command(posemend_cmd(c.args), &out), 2) << c.args << "\n" << out;
    EXPECT_NE(out.find(c.expected), std::string::npos) << c.args << "\n" << out;
  }
  // A directory named like a motion file is a located input error (exit 1), not std::bad_alloc.
  fs::create_directories(dir + "/x.amc");
  std::string out;
  EXPECT_EQ(test::run_command(posemend_cmd("convert " + asf + " " + dir + "/x.amc --out " + dir + "/o.csv"), &out), 1) << out;
  EXPECT_NE(out.find(dir + "/x.amc: error: is a directory, expected a file"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir + "/o.csv"));
  fs::remove_all(dir);
}

// Every writer's temporary file goes beside its output (core/text.h temporary_path_for): a
// missing folder is named as such, not as a temporary file that cannot be opened.
TEST(FileWriters, AMissingOutputFolderIsNamed) {
  const std::string dir = test::temp_dir("writers_folder");
  std::ofstream(dir + "/plain") << "a file";
  auto message = [](const std::string& path) {
    try {
      write_file_atomically(path, "text");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(dir + "/missing/o.csv"), dir + "/missing/o.csv: error: the folder '" + dir + "/missing' does not exist");
  EXPECT_EQ(message(dir + "/plain/o.csv"), dir + "/plain/o.csv: error: '" + dir + "/plain' is not a folder");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1) << "nothing written beside the file";
  // (Through a command: test_onnx's export to a missing folder.)
  EXPECT_EQ(message(dir + "/ok.txt"), "no error");
  EXPECT_TRUE(fs::exists(dir + "/ok.txt"));
  fs::remove_all(dir);
}

TEST(CliOptions, TyposGetASuggestion) {
  struct Case {
    std::string args, expected;
  };
  const std::vector<Case> cases = {
      {"denoise --model m.h5 x.csv --sg-windw 9", "unknown option '--sg-windw' (did you mean --sg-window?)"},
      {"stream --modle m.h5", "unknown option '--modle' (did you mean --model?)"},
      {"train --conf c.json", "unknown option '--conf' (did you mean --config?)"},
      {"trian --config c.json", "unknown command 'trian' (did you mean train?)"},
      {"evalute", "unknown command 'evalute' (did you mean evaluate?)"},
      // Nothing close: no suggestion.
      {"denoise --zz 1", "unknown option '--zz'\n"},
      {"frobnicate", "unknown command 'frobnicate'\n"},
  };
  for (const Case& c : cases) {
    std::string out;
    EXPECT_EQ(test::run_command(posemend_cmd(c.args), &out), 2) << c.args << "\n" << out;
    EXPECT_NE(out.find(c.expected), std::string::npos) << c.args << "\n" << out;
  }
}

TEST(CliOptions, VersionAndHelpSpellings) {
  std::string version, dashed, help, dashed_help, out;
  ASSERT_EQ(test::run_command(posemend_cmd("version"), &version), 0) << version;
  EXPECT_EQ(test::run_command(posemend_cmd("--version"), &dashed), 0) << dashed;
  EXPECT_EQ(dashed, version);
  ASSERT_EQ(test::run_command(posemend_cmd("denoise --help"), &dashed_help), 0) << dashed_help;
  EXPECT_EQ(test::run_command(posemend_cmd("help denoise"), &help), 0) << help;
  EXPECT_EQ(help, dashed_help);
  EXPECT_NE(help.find("usage: posemend denoise"), std::string::npos) << help;
  EXPECT_EQ(test::run_command(posemend_cmd("help"), &out), 0) << out;
  EXPECT_NE(out.find("commands:"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(posemend_cmd("help trian"), &out), 2) << out;
  EXPECT_NE(out.find("unknown command 'trian' (did you mean train?)"), std::string::npos) << out;
  EXPECT_EQ(test::run_command(posemend_cmd("help train denoise"), &out), 2) << out;
}

TEST(ReportWriter, AFailedReportLeavesNoFiguresBehind) {
  const std::string dir = test::temp_dir("writers_report");
  nlohmann::json cells = {{"mae", 0.1}, {"mae_sg", 0.1}, {"mpjpe_mm", 10.0}, {"per_joint_mm", std::vector<double>(16, 1.0)},
                          {"mae_histogram", std::vector<double>{1, 2}}};
  nlohmann::json model = {{"name", "m"}, {"kind", "model"}, {"cells", {{"both", cells}, {"occlusions", cells}, {"displacements", cells}}}};
  nlohmann::json input = {{"name", "input"}, {"kind", "input"}, {"cells", {{"both", cells}, {"occlusions", cells}, {"displacements", cells}}}};
  std::ofstream(dir + "/eval.json") << nlohmann::json{{"methods", {model, input}}}.dump();
  // The run folder has no metrics.csv: the report fails after its first figures.
  fs::create_directories(dir + "/run");
  EXPECT_THROW(write_report(dir + "/eval.json", {dir + "/run"}, dir + "/out"), InputError);
  EXPECT_FALSE(fs::exists(dir + "/out")) << "the failed report left its folder";
  fs::create_directories(dir + "/existing");
  std::ofstream(dir + "/existing/keep.txt") << "mine";
  EXPECT_THROW(write_report(dir + "/eval.json", {dir + "/run"}, dir + "/existing"), InputError);
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir + "/existing")) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"keep.txt"});
  fs::remove_all(dir);
}

}  // namespace test_writers
