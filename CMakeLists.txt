cmake_minimum_required(VERSION 3.25)
project(thermoform VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Coloring 3D-printed objects by thermoforming")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
option(THERMOFORM_BUILD_TESTS "Build the test suite" ON)
# The `fuzz` preset: clang, only the parsers and their libFuzzer targets (tests/fuzz/).
option(THERMOFORM_FUZZ "Build only the libFuzzer targets (clang)" OFF)

include(GNUInstallDirs)
include(ThermoformWarnings)
include(ThermoformDependencies)

add_subdirectory(base)
add_subdirectory(protocol)
add_subdirectory(drivers)
if(THERMOFORM_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
  return()
endif()
add_subdirectory(sim)
add_subdirectory(daemon)
add_subdirectory(web)

if(THERMOFORM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
