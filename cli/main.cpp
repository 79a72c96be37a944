// posemend: the command-line front end. Each command lives in its own file (cli/cmd_*.cpp)
// and registers itself in commands.h's table.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "cli/commands.h"

int main(int argc, char** argv) {
  using namespace posemend::cli;
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
    print_usage(stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string name = argv[1];
  const Command* cmd = find_command(name);
  if (cmd == nullptr) {
    std::fprintf(stderr, "posemend: unknown command '%s'\n", name.c_str());
    print_usage(stderr);
    return 2;
  }
  try {
    return cmd->run(argc - 1, argv + 1);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "posemend %s: %s\n(see: posemend %s --help)\n", name.c_str(), e.what(), name.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
