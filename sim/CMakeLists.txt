# thermoform::sim: the offline simulation. Depends on no other component.
add_library(thermoform_sim
  src/version.cpp
)
add_library(thermoform::sim ALIAS thermoform_sim)
target_include_directories(thermoform_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_compile_definitions(thermoform_sim PRIVATE THERMOFORM_VERSION="${PROJECT_VERSION}")
target_link_libraries(thermoform_sim
  PUBLIC Eigen3::Eigen
  PRIVATE thermoform::warnings OpenMeshCore nlohmann_json::nlohmann_json fmt::fmt)

add_executable(thermoform-sim apps/thermoform_sim_main.cpp)
target_link_libraries(thermoform-sim PRIVATE thermoform::sim thermoform::warnings CLI11::CLI11 fmt::fmt)
install(TARGETS thermoform-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
