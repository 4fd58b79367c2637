# As thermoform_component_tests(), but the slow binary gets a longer timeout (the real 300 s
# recipe runs in real time) and the hil/slow binaries depend on the executables they start.
file(GLOB all_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
file(GLOB hil_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_hil_test.cpp)
file(GLOB slow_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_slow_test.cpp)
file(GLOB support CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
set(unit_tests ${all_tests})
list(REMOVE_ITEM unit_tests ${hil_tests} ${slow_tests})
# SQLite: the store test writes a store of an older schema itself.
thermoform_add_test(test_daemon_unit LABEL unit SOURCES ${unit_tests} ${support}
  LIBS thermoform::daemon_core SQLite::SQLite3)
# The systemd verify test copies the built daemon.
add_dependencies(test_daemon_unit thermoformd)
if(hil_tests)
  thermoform_add_test(test_daemon_hil LABEL hil SOURCES ${hil_tests} ${support}
    LIBS thermoform::daemon_core nlohmann_json::nlohmann_json)
  add_dependencies(test_daemon_hil thermoformd thermoformctl thermoform-mockdev)
endif()
if(slow_tests)
  # SQLite: the storage tests read the killed daemon's store themselves.
  thermoform_add_test(test_daemon_slow LABEL slow TIMEOUT 900 SOURCES ${slow_tests} ${support}
    LIBS thermoform::daemon_core nlohmann_json::nlohmann_json SQLite::SQLite3)
  add_dependencies(test_daemon_slow thermoformd thermoformctl thermoform-mockdev)
endif()
