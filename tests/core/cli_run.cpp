#include "core/cli_run.h"

#include <sys/wait.h>

#include <array>
#include <cstdio>

namespace bodyfit::testing {

CliRun runCli(const std::string& arguments, bool withStderr) {
  const std::string command =
      std::string(BODYFIT_CLI_PATH) + " " + arguments + (withStderr ? " 2>&1" : " 2>/dev/null");
  CliRun run;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return run;
  std::array<char, 4096> buffer{};
  while (std::fgets(buffer.data(), buffer.size(), pipe)) run.output += buffer.data();
  const int status = pclose(pipe);
  run.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

}  // namespace bodyfit::testing
