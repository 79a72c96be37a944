// Helpers shared by the tests: where ../shared is, and skipping when it is absent.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "core/error.h"
#include "mocap/geometry.h"
#include "train/stop.h"

namespace posemend::test {

// A stop requested at the trainer's check after `batches` more batches (the first `batches`
// checks say no), and at every check after.
inline StopToken stop_after_batches(long batches) {
  return StopToken{nullptr, [left = batches]() mutable { return left-- <= 0; }};
}

// Three floats as a Vec3, and four stored x, y, z, w (the feature layout's and the C ABI's order)
// as a Quat: widened explicitly, as -Wdouble-promotion asks.
inline Vec3 vec3_of(const float* p) { return Vec3(static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2])); }
inline Quat quat_of_xyzw(const float* q) {
  return Quat(static_cast<double>(q[3]), static_cast<double>(q[0]), static_cast<double>(q[1]), static_cast<double>(q[2]));
}

// The shared data folder: $POSEMEND_SHARED if set, else ../shared beside the checkout.
std::string shared_dir();
// shared_dir() + "/" + rel if it exists, else "" (the caller skips).
std::string shared_path(const std::string& rel);
// The project's source tree and the tests' own small data files.
std::string source_dir();
std::string test_data(const std::string& rel);
// The posemend binary built beside the tests.
std::string posemend_binary();
// A fresh empty temporary directory for one test; the caller removes it (or use TempDir).
std::string temp_dir(const std::string& tag);
// A fresh empty temporary directory, removed with everything in it when this goes out of scope
// (also when an ASSERT returns early).
class TempDir {
 public:
  explicit TempDir(const std::string& tag) : path_(temp_dir(tag)) {}
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string operator/(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};
// The message of the InputError `f` throws, or "no error" (for pinning a reader's error text).
inline std::string input_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}
// Runs a shell command, returns its exit status and captures stdout+stderr.
int run_command(const std::string& cmd, std::string* output);
// `s` as one POSIX shell word for run_command: single-quoted, each ' inside written as '\''.
std::string shell_quote(const std::string& s);

}  // namespace posemend::test

// Skips the current test with a message naming what is missing.
#define POSEMEND_REQUIRE_SHARED(path_var, rel)                                                       \
  const std::string path_var = ::posemend::test::shared_path(rel);                                   \
  if (path_var.empty()) {                                                                             \
    GTEST_SKIP() << "shared data not found: " << ::posemend::test::shared_dir() << "/" << (rel)      \
                 << " (set POSEMEND_SHARED to the shared/ folder)";                                   \
  }

// Skips a test that runs a program built without the sanitizers (mono, the C consumer) against
// libposemend in the clang sanitizer build, where such a program cannot load the library (the
// sanitizer runtimes live in each instrumented executable): tests/CMakeLists.txt.
#define POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS()                                                               \
  if (!POSEMEND_EXTERNAL_PROGRAMS)                                                                              \
  GTEST_SKIP() << "clang sanitizer build: programs without the sanitizers cannot load this libposemend; this test " \
                  "runs in the release build"
