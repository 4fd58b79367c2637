# Every test binary is a GoogleTest executable; each case is registered with
# gtest_discover_tests and carries one label: unit, hil (real processes and
# sockets), slow, or long: a slow binary's cases whose suite name ends in "Long"
# take more than ten minutes alone and run only on request (`ctest --preset long`),
# not in the suite the README's test command runs. RESOURCE_LOCK names a resource the cases hold while they run: ctest runs no
# two cases holding the same one at the same time.
function(thermoform_add_test name)
  cmake_parse_arguments(ARG "" "LABEL;TIMEOUT;RESOURCE_LOCK" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    message(FATAL_ERROR "thermoform_add_test(${name}): LABEL unit|hil|slow is required")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} thermoform::warnings GTest::gtest GTest::gtest_main
                                        GTest::gmock)
  # tests/shared/: what the components' tests share ("shared/...").
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    THERMOFORM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    THERMOFORM_BINARY_DIR="${PROJECT_BINARY_DIR}"
    THERMOFORM_PROJECT_VERSION="${PROJECT_VERSION}")
  set(lock)
  if(ARG_RESOURCE_LOCK)
    set(lock RESOURCE_LOCK ${ARG_RESOURCE_LOCK})
  endif()
  if(ARG_LABEL STREQUAL "slow")
    gtest_discover_tests(${name} TEST_FILTER "-*Long.*"
      PROPERTIES LABELS slow TIMEOUT ${ARG_TIMEOUT} ${lock}
      DISCOVERY_TIMEOUT 60)
    gtest_discover_tests(${name} TEST_FILTER "*Long.*"
      PROPERTIES LABELS long TIMEOUT 3600 ${lock}
      DISCOVERY_TIMEOUT 60)
  else()
    gtest_discover_tests(${name}
      PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT} ${lock}
      DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

include(component_tests.cmake)

add_subdirectory(base)
add_subdirectory(sim)
add_subdirectory(protocol)
add_subdirectory(drivers)
add_subdirectory(daemon)
add_subdirectory(web)

# The tree passes clang-format (tools/check-format); clang-tidy runs on demand.
find_program(CLANG_FORMAT_EXE clang-format)
if(CLANG_FORMAT_EXE)
  add_test(NAME Style.ClangFormatClean COMMAND ${PROJECT_SOURCE_DIR}/tools/check-format
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(Style.ClangFormatClean PROPERTIES LABELS unit)
endif()
