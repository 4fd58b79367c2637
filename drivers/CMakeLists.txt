# thermoform::drivers: the vacuum former's hardware layer. Depends only on base.
file(GLOB THERMOFORM_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(thermoform_drivers
  ${THERMOFORM_DRIVERS_SOURCES}
)
add_library(thermoform::drivers ALIAS thermoform_drivers)
target_include_directories(thermoform_drivers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_definitions(thermoform_drivers PRIVATE THERMOFORM_VERSION="${PROJECT_VERSION}")
target_link_libraries(thermoform_drivers
  PUBLIC thermoform::base
  PRIVATE thermoform::warnings PkgConfig::MODBUS PkgConfig::GPIODCXX PkgConfig::SERIALPORT
          nlohmann_json::nlohmann_json fmt::fmt)

# The Modbus server simulating the vacuum former (docs/drivers.md).
add_executable(thermoform-mockdev apps/mockdev_main.cpp)
target_link_libraries(thermoform-mockdev PRIVATE thermoform::drivers thermoform::warnings
  CLI11::CLI11 fmt::fmt PkgConfig::MODBUS)
install(TARGETS thermoform-mockdev RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# Benchmark, not a test: Modbus TCP scan round-trip latency against mockdev on loopback.
add_executable(thermoform-scan-bench apps/scan_bench_main.cpp)
target_link_libraries(thermoform-scan-bench PRIVATE thermoform::drivers thermoform::warnings CLI11::CLI11 fmt::fmt)
add_dependencies(thermoform-scan-bench thermoform-mockdev)
