// thermoformctl: the operator's command line, a client of thermoformd's socket.
#include <fmt/format.h>

#include <CLI/CLI.hpp>

#include "thermoform/protocol/version.hpp"

int main(int argc, char** argv)
{
  CLI::App app{"thermoformctl: operate the thermoforming machine through thermoformd"};
  app.set_version_flag("--version", fmt::format("thermoformctl {}", thermoform::protocol::version()));
  CLI11_PARSE(app, argc, argv);
  return 0;
}
