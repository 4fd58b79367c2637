# Test files of a component folder and its concern subfolders, sorted by label through their name:
#   *_test.cpp -> unit, *_hil_test.cpp -> hil, *_slow_test.cpp -> slow
# one binary per label, so a slow or hil case never runs under the unit label. SLOW_RESOURCE_LOCK:
# the slow cases hold this lock (ctest runs one of them at a time).
function(thermoform_component_tests component)
  cmake_parse_arguments(ARG "" "SLOW_RESOURCE_LOCK" "LIBS" ${ARGN})
  file(GLOB_RECURSE all_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
  file(GLOB_RECURSE hil_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_hil_test.cpp)
  file(GLOB_RECURSE slow_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_slow_test.cpp)
  file(GLOB support CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
  set(unit_tests ${all_tests})
  if(hil_tests OR slow_tests)
    list(REMOVE_ITEM unit_tests ${hil_tests} ${slow_tests})
  endif()
  foreach(label unit hil slow)
    if(${label}_tests)
      # Slow cases run whole simulations; on a loaded 2-core machine they need room.
      set(timeout 300)
      set(lock)
      if(label STREQUAL "slow")
        set(timeout 1200)
        set(lock ${ARG_SLOW_RESOURCE_LOCK})
      endif()
      thermoform_add_test(test_${component}_${label} LABEL ${label} TIMEOUT ${timeout} RESOURCE_LOCK "${lock}"
        SOURCES ${${label}_tests} ${support} LIBS ${ARG_LIBS})
      # Tests in concern subfolders include "support/..." from the component's test folder.
      target_include_directories(test_${component}_${label} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    endif()
  endforeach()
endfunction()
