# The bridge's unit tests run it in-process against a fake daemon socket; the hil/slow tests start
# thermoformd, thermoform-mockdev, thermoform-web and headless Chromium.
thermoform_component_tests(web LIBS thermoform::web)
if(TARGET test_web_hil)
  target_include_directories(test_web_hil PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon)
  add_dependencies(test_web_hil thermoform-web thermoformd thermoformctl thermoform-mockdev)
endif()
if(TARGET test_web_slow)
  target_include_directories(test_web_slow PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon)
  add_dependencies(test_web_slow thermoform-web thermoformd thermoformctl thermoform-mockdev)
endif()
# The systemd verify test copies the built thermoform-web.
add_dependencies(test_web_unit thermoform-web)
# The hil test reads thermoformd's socket directly too (the header-only client).
if(TARGET test_web_hil)
  target_include_directories(test_web_hil PRIVATE ${PROJECT_SOURCE_DIR}/daemon/include)
endif()
if(TARGET test_web_slow)
  target_include_directories(test_web_slow PRIVATE ${PROJECT_SOURCE_DIR}/daemon/include)
endif()
