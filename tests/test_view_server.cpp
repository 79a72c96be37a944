// `posemend view`'s HTTP server under hostile clients (issue 15), on loopback only, bounded in
// connections and time: bare-LF requests are answered; only Host localhost / 127.0.0.1 / [::1]
// is served (a DNS-rebinding page gets 403); at most 16 connections are served at once (more get
// 503 at once, and idle connections do not make threads); a client that drip-feeds its request
// head is cut off at the 10 s deadline with 408. And `view --out` writes its page folder whole or
// not at all. The page is a stand-in folder with the files view looks for (POSEMEND_VIEWER_DIR), so
// no npm packages are needed.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/text.h"
#include "infer/pose_json.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

extern char** environ;

namespace posemend::test_view_server {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

using test::shell_quote;

// A stand-in for the built page: the files `view` requires, `bulk_bytes` of script in one.
void write_fake_viewer(const std::string& dir, std::size_t bulk_bytes) {
  fs::create_directories(dir + "/vendor");
  std::ofstream(dir + "/index.html") << "<!doctype html><title>posemend viewer</title>\n";
  std::ofstream(dir + "/style.css") << "body {}\n";
  std::ofstream(dir + "/viewer.bundle.js") << "// " << std::string(bulk_bytes, 'x') << "\n";
  for (const char* f : {"vendor/ort.wasm.min.js", "vendor/ort-wasm-simd-threaded.mjs", "vendor/ort-wasm-simd-threaded.wasm"})
    std::ofstream(dir + "/" + f) << "stand-in\n";
}

int connect_loopback(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  timeval tv{20, 0};  // no test read waits longer
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return fd;
}

// Everything the server sends until it closes (or 20 s pass).
std::string read_all(int fd) {
  std::string out;
  char buf[4096];
  ssize_t k;
  while ((k = ::recv(fd, buf, sizeof buf, 0)) > 0) out.append(buf, static_cast<std::size_t>(k));
  return out;
}

class ViewServer : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::temp_dir("view_server");
    write_fake_viewer(dir_ + "/viewer", 1000);
    ::setenv("POSEMEND_VIEWER_DIR", (dir_ + "/viewer").c_str(), 1);
    const PoseSequence s = test::walking_figure(5, 30.0);
    json_ = dir_ + "/walk.json";
    std::ofstream(json_) << viewer_json(s, nullptr, nullptr, nullptr, Convention::kNative).dump();
  }
  void TearDown() override {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    ::unsetenv("POSEMEND_VIEWER_DIR");
    fs::remove_all(dir_);
  }

  // Starts `posemend view` on any free port and returns the port from its first line.
  int start() {
    const std::string bin = test::posemend_binary(), log = dir_ + "/view.log";
    std::vector<std::string> args = {bin, "view", json_, "--port", "0"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    const int rc = posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) return -1;
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (Clock::now() < deadline) {
      const std::string text = fs::exists(log) ? read_text_file(log) : "";
      const std::size_t at = text.find("http://127.0.0.1:");
      if (at != std::string::npos && text.find('\n', at) != std::string::npos) return std::atoi(text.c_str() + at + 17);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }

  std::string request(int port, const std::string& text) {
    const int fd = connect_loopback(port);
    if (fd < 0) return "(no connection)";
    ::send(fd, text.data(), text.size(), MSG_NOSIGNAL);
    const std::string r = read_all(fd);
    ::close(fd);
    return r;
  }

  int threads() const {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/status");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind("Threads:", 0) == 0) return std::atoi(line.c_str() + 8);
    return -1;
  }

  std::string dir_, json_;
  pid_t pid_ = -1;
};

TEST_F(ViewServer, AnswersBareLfRequestsAndOnlyLoopbackHosts) {
  const int port = start();
  ASSERT_GT(port, 0) << read_text_file(dir_ + "/view.log");
  const std::string p = std::to_string(port);
  // Bare LF line ends, as some clients send them: answered (they used to get nothing).
  EXPECT_EQ(request(port, "GET / HTTP/1.1\nHost: 127.0.0.1\n\n").rfind("HTTP/1.0 200 OK\r\n", 0), 0u);
  EXPECT_EQ(request(port, "GET / HTTP/1.1\n\n").rfind("HTTP/1.0 403 Forbidden\r\n", 0), 0u);  // a reply, no Host
  for (const std::string& host : std::vector<std::string>{"127.0.0.1", "127.0.0.1:" + p, "localhost", "LocalHost:" + p, "[::1]", "[::1]:" + p}) {
    const std::string r = request(port, "GET /index.html HTTP/1.1\r\nHost: " + host + "\r\n\r\n");
    EXPECT_EQ(r.rfind("HTTP/1.0 200 OK\r\n", 0), 0u) << host << ": " << r.substr(0, 60);
    EXPECT_NE(r.find("posemend viewer"), std::string::npos) << host;
  }
  // A DNS-rebinding page's own name, and look-alikes.
  for (const std::string& host : std::vector<std::string>{"evil.example", "evil.example:" + p, "127.0.0.1.evil.example", "localhost.evil.example",
                                 "localhost:80x", "[::1]x", ""}) {
    const std::string r = request(port, "GET /data/walk.json HTTP/1.1\r\nHost: " + host + "\r\n\r\n");
    EXPECT_EQ(r.rfind("HTTP/1.0 403 Forbidden\r\n", 0), 0u) << "'" << host << "': " << r.substr(0, 60);
    EXPECT_EQ(r.find("posemend-viewer"), std::string::npos) << host;
  }
  // The recording itself, to a loopback Host.
  EXPECT_NE(request(port, "GET /data/walk.json HTTP/1.0\r\nHost: localhost\r\n\r\n").find("posemend-viewer"), std::string::npos);
  // SIGTERM stops it like Ctrl-C, with status 0.
  ASSERT_EQ(::kill(pid_, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid_, &status, 0), pid_);
  pid_ = -1;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
}

TEST_F(ViewServer, CapsConnectionsAndCutsOffADripFedRequest) {
  const int port = start();
  ASSERT_GT(port, 0) << read_text_file(dir_ + "/view.log");
  const int base_threads = threads();
  // 40 idle connections: 16 are served (each waits for its request), the rest get 503 at once.
  std::vector<int> idle;
  int refused = 0;
  for (int i = 0; i < 40; ++i) {
    const int fd = connect_loopback(port);
    ASSERT_GE(fd, 0);
    idle.push_back(fd);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the server accepts them all
  EXPECT_LE(threads(), base_threads + 16) << "a thread per idle connection";
  for (int fd : idle) {
    timeval tv{0, 200000};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    char buf[64] = {};
    const ssize_t k = ::recv(fd, buf, sizeof buf - 1, 0);
    if (k > 0 && std::string(buf).rfind("HTTP/1.0 503 Service Unavailable", 0) == 0) ++refused;
  }
  EXPECT_EQ(refused, 40 - 16);
  // Freed connections make room again.
  for (int fd : idle) ::close(fd);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(request(port, "GET / HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n").rfind("HTTP/1.0 200 OK\r\n", 0), 0u);

  // A request head dripped a byte every 200 ms never ends; the whole head has 10 s (a per-read
  // timeout would have let it stay for ever).
  const int fd = connect_loopback(port);
  ASSERT_GE(fd, 0);
  const auto t0 = Clock::now();
  const std::string drip = "GET / HTTP/1.1\r\nX-Slow: " + std::string(1000, 'a');
  std::string reply;
  for (std::size_t i = 0; i < drip.size() && Clock::now() - t0 < std::chrono::seconds(20); ++i) {
    if (::send(fd, &drip[i], 1, MSG_NOSIGNAL) != 1) break;
    timeval tv{0, 200000};
    ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    char buf[256];
    const ssize_t k = ::recv(fd, buf, sizeof buf, 0);
    if (k > 0) {
      reply.append(buf, static_cast<std::size_t>(k));
      break;
    }
    if (k == 0) break;
  }
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  ::close(fd);
  EXPECT_EQ(reply.rfind("HTTP/1.0 408 Request Timeout\r\n", 0), 0u) << reply;
  EXPECT_GT(s, 9.0);
  EXPECT_LT(s, 15.0);
}

// `view --out` on a full disk used to leave a partial page folder. The disk fills here by the
// file-size limit (ulimit -f, SIGXFSZ ignored so that writes fail with EFBIG instead).
TEST_F(ViewServer, OutWritesThePageFolderWholeOrNotAtAll) {
  write_fake_viewer(dir_ + "/big", 400000);
  const std::string page = dir_ + "/page";
  std::string out;
  const std::string view = test::posemend_binary() + " view " + shell_quote(json_) + " --no-serve --out " + shell_quote(page);
  std::ofstream(dir_ + "/full.sh") << "trap '' XFSZ\nulimit -f 100\nexport POSEMEND_VIEWER_DIR=" << shell_quote(dir_ + "/big") << "\nexec "
                                    << view << "\n";
  EXPECT_EQ(test::run_command("bash " + shell_quote(dir_ + "/full.sh"), &out), 1) << out;
  EXPECT_NE(out.find("error"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(page)) << "a partial page folder was left";
  for (const auto& e : fs::directory_iterator(dir_)) EXPECT_EQ(e.path().filename().string().find("page."), std::string::npos) << e.path();
  // Without the limit it is written; written again, it is replaced whole.
  ASSERT_EQ(test::run_command(view, &out), 0) << out;
  EXPECT_TRUE(fs::is_regular_file(page + "/index.html"));
  EXPECT_TRUE(fs::is_regular_file(page + "/recording.js"));
  EXPECT_TRUE(fs::is_regular_file(page + "/data/walk.json"));
  std::ofstream(page + "/stale.txt") << "from before";
  ASSERT_EQ(test::run_command(view + "/", &out), 0) << out;  // DIR/ names DIR itself
  EXPECT_FALSE(fs::exists(page + "/stale.txt"));
  EXPECT_TRUE(fs::is_regular_file(page + "/recording.js"));
  // A folder of other files is never replaced.
  fs::create_directories(dir_ + "/mine");
  std::ofstream(dir_ + "/mine/notes.txt") << "keep me";
  EXPECT_EQ(test::run_command(test::posemend_binary() + " view " + shell_quote(json_) + " --no-serve --out " + shell_quote(dir_ + "/mine"), &out), 1);
  EXPECT_NE(out.find("is not a viewer page folder"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(dir_ + "/mine/notes.txt"));
}

}  // namespace
}  // namespace posemend::test_view_server
