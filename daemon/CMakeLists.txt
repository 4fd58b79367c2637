# thermoform::daemon_core: the service that plans with sim and forms through drivers.
# The only component allowed to depend on the others.
file(GLOB THERMOFORM_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(thermoform_daemon_core
  ${THERMOFORM_DAEMON_SOURCES}
)
add_library(thermoform::daemon_core ALIAS thermoform_daemon_core)
target_include_directories(thermoform_daemon_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_definitions(thermoform_daemon_core PRIVATE THERMOFORM_VERSION="${PROJECT_VERSION}")
target_link_libraries(thermoform_daemon_core
  PUBLIC thermoform::sim thermoform::drivers thermoform::protocol thermoform::asio spdlog::spdlog
  PRIVATE thermoform::warnings fmt::fmt SQLite::SQLite3
          PkgConfig::SYSTEMD)

add_executable(thermoformd apps/thermoformd_main.cpp)
target_link_libraries(thermoformd PRIVATE thermoform::daemon_core thermoform::warnings
  CLI11::CLI11 spdlog::spdlog fmt::fmt PkgConfig::SYSTEMD)

# The operator CLI speaks only the protocol; it never links the daemon's internals.
add_executable(thermoformctl apps/thermoformctl_main.cpp)
# The client is header-only (rpc_client.hpp): the CLI needs the daemon's include path, not its library.
target_include_directories(thermoformctl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(thermoformctl PRIVATE thermoform::protocol thermoform::warnings
  CLI11::CLI11 fmt::fmt PkgConfig::SERIALPORT)

install(TARGETS thermoformd thermoformctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
