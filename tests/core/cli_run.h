// Runs the bodyfit CLI (BODYFIT_CLI_PATH) as a user would, for the tests of its commands.
#pragma once

#include <string>

namespace bodyfit::testing {

struct CliRun {
  int exitCode = -1;   // -1 when the process could not be run or did not exit normally
  std::string output;  // stdout, and stderr unless left out
};

// `arguments` go to a shell after the executable's path.
CliRun runCli(const std::string& arguments, bool withStderr = true);

}  // namespace bodyfit::testing
