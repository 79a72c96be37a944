// posemend: the command-line front end. Each command lives in its own file (cli/cmd_*.cpp)
// and registers itself in commands.h's table.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <string>

#include "cli/commands.h"
#include "core/allocator.h"
#include "nn/cpu_features.h"

namespace {

// Every command's output to stdout is checked once, at the end: a full disk or a closed pipe
// behind stdout (`posemend ... > /dev/full`) must not pass as success.
int checked_stdout(int status) {
  errno = 0;
  std::cout.flush();  // through stdout's buffer (synced with stdio): a failure sets errno here
  int err = errno;
  const bool flush_failed = std::fflush(stdout) != 0;
  if (err == 0) err = errno;
  if (flush_failed || std::ferror(stdout) || !std::cout) {
    std::fprintf(stderr, "posemend: error: writing to standard output failed: %s\n",
                 err != 0 ? std::strerror(err) : "I/O error");
    return status != 0 ? status : 1;
  }
  return status;
}

int run(int argc, char** argv);

}  // namespace

int main(int argc, char** argv) {
  posemend::keep_freed_memory();  // trial after trial without page faults (core/allocator.h)
  return checked_stdout(run(argc, argv));
}

namespace {

int run(int argc, char** argv) {
  using namespace posemend::cli;
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
      (argc == 2 && std::strcmp(argv[1], "help") == 0)) {
    print_usage(stdout);
    return argc < 2 ? 2 : 0;
  }
  // `posemend --version` is `posemend version`; `posemend help CMD` is `posemend CMD --help`.
  std::string name = argv[1];
  int cmd_argc = argc - 1;
  char** cmd_argv = argv + 1;
  char help_flag[] = "--help";
  char* help_argv[] = {argv[argc > 2 ? 2 : 1], help_flag, nullptr};
  if (name == "--version" || name == "-V") name = "version";
  if (name == "help") {
    if (argc > 3) {
      std::fprintf(stderr, "posemend help: expected one command, got %d arguments\n", argc - 2);
      return 2;
    }
    name = argv[2];
    cmd_argc = 2;
    cmd_argv = help_argv;
  }
  const Command* cmd = find_command(name);
  if (cmd == nullptr) {
    std::fprintf(stderr, "posemend: %s\n", unknown_command_message(name).c_str());
    print_usage(stderr);
    return 2;
  }
  // An invalid POSEMEND_ISA (nn/cpu_features.h) is a usage error before any work starts.
  try {
    posemend::nn::active_isa();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "posemend: error: %s\n", e.what());
    return 2;
  }
  try {
    return cmd->run(cmd_argc, cmd_argv);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "posemend %s: %s\n(see: posemend %s --help)\n", name.c_str(), e.what(), name.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}

}  // namespace
