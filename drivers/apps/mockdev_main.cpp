// thermoform-mockdev: a simulated vacuum former that is a real Modbus server.
#include <fmt/format.h>

#include <CLI/CLI.hpp>

#include "thermoform/drivers/version.hpp"

int main(int argc, char** argv)
{
  CLI::App app{"thermoform-mockdev: mock vacuum former over Modbus TCP/RTU"};
  app.set_version_flag("--version", fmt::format("thermoform-mockdev {}", thermoform::drivers::version()));
  CLI11_PARSE(app, argc, argv);
  return 0;
}
