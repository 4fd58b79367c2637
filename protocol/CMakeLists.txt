# thermoform::protocol: the JSON-RPC wire format shared by daemon and clients.
# Depends only on base.
file(GLOB THERMOFORM_PROTOCOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(thermoform_protocol
  ${THERMOFORM_PROTOCOL_SOURCES}
)
add_library(thermoform::protocol ALIAS thermoform_protocol)
target_include_directories(thermoform_protocol PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_definitions(thermoform_protocol PRIVATE THERMOFORM_VERSION="${PROJECT_VERSION}")
target_link_libraries(thermoform_protocol
  PUBLIC thermoform::base nlohmann_json::nlohmann_json
  PRIVATE thermoform::warnings fmt::fmt)
