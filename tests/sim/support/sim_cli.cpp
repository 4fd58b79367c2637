#include "sim_cli.hpp"

#include <sys/wait.h>

#include <cstdio>

namespace thermoform::sim::testing {

CliRun run_sim_cli(const std::string& arguments)
{
  const std::string command =
      std::string(THERMOFORM_BINARY_DIR) + "/sim/thermoform-sim " + arguments + " 2>&1";
  CliRun run;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) {
    return run;
  }
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) {
    run.output += buffer;
  }
  const int status = ::pclose(pipe);
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

}  // namespace thermoform::sim::testing
