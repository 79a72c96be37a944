// Building tests/capi/consumer (a C99 program against the installed posemend.h) against a build
// of libposemend: the host's (tests/test_capi.cpp) or a cross build's (tests/test_cross.cpp).
#pragma once

#include <string>
#include <vector>

namespace posemend::test {

struct ConsumerBuild {
  std::string cmake;          // the cmake program
  std::string library_build;  // a configured and built folder holding libposemend
  std::string dir;            // where the prefix (dir/prefix) and the consumer's build go
  std::string compiler_args;  // "-DCMAKE_C_COMPILER=..." or "-DCMAKE_TOOLCHAIN_FILE=..."
  std::string exe_suffix;     // ".exe" for Windows
};

// Installs b.library_build into b.dir/prefix and builds the consumer against it. Returns the
// consumer's path, or "" after recording a test failure with the commands' output.
std::string build_c_consumer(const ConsumerBuild& b);

// The checksum the consumer prints ("consumer positions sum X"), NaN when it is absent.
double consumer_checksum(const std::string& output);

// The values the consumer wrote to its second argument's file (whitespace-separated numbers).
std::vector<double> read_consumer_values(const std::string& path);

}  // namespace posemend::test
