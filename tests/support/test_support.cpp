#include "support/test_support.h"

#include "support/csv_rows.h"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/wait.h>

namespace posemend::test {

std::string shared_dir() {
  if (const char* env = std::getenv("POSEMEND_SHARED"); env != nullptr && *env != '\0') return env;
  return POSEMEND_SHARED_DEFAULT;
}

std::string shared_path(const std::string& rel) {
  const std::string p = shared_dir() + "/" + rel;
  return std::filesystem::exists(p) ? p : std::string();
}

std::string source_dir() { return POSEMEND_SOURCE_DIR; }
std::string test_data(const std::string& rel) { return std::string(POSEMEND_TEST_DATA) + "/" + rel; }
std::string posemend_binary() { return POSEMEND_BINARY; }

std::string temp_dir(const std::string& tag) {
  std::random_device rd;
  const auto base = std::filesystem::temp_directory_path() /
                    ("posemend-test-" + tag + "-" + std::to_string(rd()));
  std::filesystem::create_directories(base);
  return base.string();
}

TempDir::~TempDir() {
  std::error_code ignored;  // a destructor must not throw; a leftover folder is only untidy
  std::filesystem::remove_all(path_, ignored);
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

int run_command(const std::string& cmd, std::string* output) {
  std::string full = cmd + " 2>&1";
  FILE* pipe = popen(full.c_str(), "r");
  if (pipe == nullptr) return -1;
  std::array<char, 4096> buf{};
  std::string out;
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  const int status = pclose(pipe);
  if (output != nullptr) *output = out;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<std::map<std::string, std::string>> read_csv_rows(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) header.push_back(h);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    std::map<std::string, std::string> row;
    std::stringstream ls(line);
    std::size_t i = 0;
    for (std::string v; std::getline(ls, v, ',') && i < header.size(); ++i) row[header[i]] = v;
    rows.push_back(row);
  }
  return rows;
}

}  // namespace posemend::test
