// thermoformd: the long-running service that plans and forms jobs.
#include <CLI/CLI.hpp>

#include "thermoform/daemon_core/version.hpp"

int main(int argc, char** argv)
{
  CLI::App app{"thermoformd: thermoforming job service"};
  app.set_version_flag("--version", thermoform::daemon_core::version_banner());
  CLI11_PARSE(app, argc, argv);
  return 0;
}
