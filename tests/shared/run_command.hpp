#pragma once
// Runs a shell command for a test and keeps its exit status and everything it printed (stdout and
// stderr): the one popen loop the components' tests share.

#include <array>
#include <cstdio>
#include <string>

namespace thermoform::testing {

struct CommandOutput {
  int status = -1;  ///< pclose()'s status (0: exited 0), -1 when the shell could not start
  std::string text;
};

inline CommandOutput run_command(const std::string& command)
{
  CommandOutput out;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) {
    return out;
  }
  std::array<char, 4096> buffer{};
  while (std::fgets(buffer.data(), static_cast<int>(buffer.size()), pipe) != nullptr) {
    out.text += buffer.data();
  }
  out.status = ::pclose(pipe);
  return out;
}

}  // namespace thermoform::testing
