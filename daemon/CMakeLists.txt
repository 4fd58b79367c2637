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
  PUBLIC thermoform::base thermoform::sim thermoform::drivers thermoform::protocol thermoform::asio
         spdlog::spdlog
  PRIVATE thermoform::warnings fmt::fmt SQLite::SQLite3
          PkgConfig::SYSTEMD)

add_executable(thermoformd apps/thermoformd_main.cpp)
target_compile_definitions(thermoformd PRIVATE
  THERMOFORMD_DEFAULT_CONFIG="${CMAKE_INSTALL_FULL_SYSCONFDIR}/thermoform/thermoformd.json")
target_link_libraries(thermoformd PRIVATE thermoform::daemon_core thermoform::warnings
  CLI11::CLI11 spdlog::spdlog fmt::fmt PkgConfig::SYSTEMD)

# The operator CLI speaks only the protocol; it never links the daemon's internals, and links the
# drivers only for `thermoformctl ports` (their serial port listing).
add_executable(thermoformctl apps/thermoformctl_main.cpp)
# The client is header-only (rpc_client.hpp): the CLI needs the daemon's include path, not its library.
target_include_directories(thermoformctl PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(thermoformctl PRIVATE thermoform::protocol thermoform::drivers thermoform::warnings
  CLI11::CLI11 fmt::fmt)

install(TARGETS thermoformd thermoformctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The unit names the default-prefix paths; an install to another prefix gets them rewritten.
file(READ ${PROJECT_SOURCE_DIR}/systemd/thermoformd.service THERMOFORM_UNIT)
string(REPLACE "/usr/local/bin" "${CMAKE_INSTALL_FULL_BINDIR}" THERMOFORM_UNIT "${THERMOFORM_UNIT}")
string(REPLACE "/usr/local/etc/thermoform" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/thermoform" THERMOFORM_UNIT
       "${THERMOFORM_UNIT}")
string(REPLACE "/usr/local/share/doc/thermoform" "${CMAKE_INSTALL_FULL_DOCDIR}" THERMOFORM_UNIT "${THERMOFORM_UNIT}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/thermoformd.service "${THERMOFORM_UNIT}")
file(READ ${PROJECT_SOURCE_DIR}/config/thermoformd.json THERMOFORM_DAEMON_CONFIG)
string(REPLACE "/usr/local/share/thermoform" "${CMAKE_INSTALL_FULL_DATADIR}/thermoform" THERMOFORM_DAEMON_CONFIG
       "${THERMOFORM_DAEMON_CONFIG}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/thermoformd.json "${THERMOFORM_DAEMON_CONFIG}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/systemd/thermoformd.service ${PROJECT_SOURCE_DIR}/config/thermoformd.json)

install(FILES ${CMAKE_CURRENT_BINARY_DIR}/thermoformd.service DESTINATION lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/thermoform.sysusers DESTINATION lib/sysusers.d RENAME thermoform.conf)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/thermoformd.json
        DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/thermoform)
# The daemon config names config/devices/mock.json; sim installs machines/ and materials/ beside it.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/jobs ${PROJECT_SOURCE_DIR}/config/examples
                  ${PROJECT_SOURCE_DIR}/config/devices
        DESTINATION ${CMAKE_INSTALL_DATADIR}/thermoform/config OPTIONAL)
install(FILES ${PROJECT_SOURCE_DIR}/docs/protocol.md ${PROJECT_SOURCE_DIR}/docs/jobs.md
              ${PROJECT_SOURCE_DIR}/docs/daemon.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)

# Benchmark, not a test: socket round trip with 64 clients and the e-stop reaction.
add_executable(thermoform-daemon-bench apps/daemon_bench_main.cpp)
target_link_libraries(thermoform-daemon-bench PRIVATE thermoform::daemon_core thermoform::warnings
  CLI11::CLI11 fmt::fmt)
# The reference server `status --reference-rounds` compares thermoformd with, from the source tree.
target_compile_definitions(thermoform-daemon-bench PRIVATE
  THERMOFORM_REFERENCE_STATUS_SERVER="${CMAKE_CURRENT_SOURCE_DIR}/apps/reference_status_server.py")
