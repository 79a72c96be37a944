// SIGTERM is handled exactly like SIGINT (issue 15): a `posemend train` stopped by a service
// manager saves its checkpoint and exits with the status documented for Ctrl-C (130), instead
// of dying of the signal (143, nothing saved). Needs no shared data.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/text.h"
#include "support/synthetic_prepared.h"
#include "support/test_support.h"

extern char** environ;

namespace posemend::test_signals {
namespace {

namespace fs = std::filesystem;

// Starts `argv` with stdout and stderr to `log`; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0 ? pid : -1;
}

TEST(Signals, SigtermStopsTrainLikeCtrlC) {
  const std::string dir = test::temp_dir("sigterm");
  test::write_synthetic_prepared(dir + "/data.h5", 12, 200);
  // Far more epochs than the test waits for, and no early stopping: only the signal ends it.
  std::ofstream(dir + "/c.json") << R"({"model": {"width": 16}, "epochs": 100000, "batch_size": 32, "threads": 1,
      "cross_validation": {"folds": 2}, "early_stopping": {"patience": 0}})";
  const std::string run = dir + "/run";
  const pid_t pid = spawn({test::posemend_binary(), "train", "--quiet", "--config", dir + "/c.json", "--data", dir + "/data.h5",
                           "--out", run},
                          dir + "/out.txt");
  ASSERT_GT(pid, 0);
  // Wait until the handler is surely installed: the first epoch's checkpoint is written.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  int status = 0;
  bool exited = false;
  while (!fs::exists(run + "/checkpoint.h5") && std::chrono::steady_clock::now() < deadline) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      exited = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(exited) << "train ended before the signal: " << read_text_file(dir + "/out.txt");
  ASSERT_TRUE(fs::exists(run + "/checkpoint.h5")) << "no checkpoint within 60 s";
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  const std::string out = read_text_file(dir + "/out.txt");
  ASSERT_TRUE(WIFEXITED(status)) << "died of signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0) << "; " << out;
  EXPECT_EQ(WEXITSTATUS(status), 130) << out;  // the README's status for Ctrl-C
  EXPECT_TRUE(fs::exists(run + "/checkpoint.h5"));
  EXPECT_FALSE(fs::exists(run + "/model.h5"));
  EXPECT_NE(read_text_file(run + "/train.log").find("checkpoint saved"), std::string::npos) << read_text_file(run + "/train.log");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace posemend::test_signals
