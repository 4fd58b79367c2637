# thermoform::base: what every component may use (strict JSON reading, the clock, error codes,
# enum names). Depends on no other component; every other component may depend on it.
file(GLOB THERMOFORM_BASE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(thermoform_base ${THERMOFORM_BASE_SOURCES})
add_library(thermoform::base ALIAS thermoform_base)
target_include_directories(thermoform_base PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(thermoform_base
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE thermoform::warnings fmt::fmt)
target_compile_definitions(thermoform_base PRIVATE THERMOFORM_VERSION="${PROJECT_VERSION}")
