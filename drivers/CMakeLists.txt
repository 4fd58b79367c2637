# thermoform::drivers: the vacuum former's hardware layer. Depends on no other component.
file(GLOB THERMOFORM_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(thermoform_drivers
  ${THERMOFORM_DRIVERS_SOURCES}
)
add_library(thermoform::drivers ALIAS thermoform_drivers)
target_include_directories(thermoform_drivers PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_definitions(thermoform_drivers PRIVATE THERMOFORM_VERSION="${PROJECT_VERSION}")
target_link_libraries(thermoform_drivers
  PRIVATE thermoform::warnings PkgConfig::MODBUS PkgConfig::GPIODCXX PkgConfig::SERIALPORT
          nlohmann_json::nlohmann_json fmt::fmt)

add_executable(thermoform-mockdev apps/mockdev_main.cpp)
target_link_libraries(thermoform-mockdev PRIVATE thermoform::drivers thermoform::warnings
  CLI11::CLI11 fmt::fmt PkgConfig::MODBUS)
install(TARGETS thermoform-mockdev RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
