thermoform_component_tests(drivers LIBS thermoform::drivers nlohmann_json::nlohmann_json)
# The hil tests spawn thermoform-mockdev.
if(TARGET test_drivers_hil)
  add_dependencies(test_drivers_hil thermoform-mockdev)
endif()
