thermoform_component_tests(drivers LIBS thermoform::drivers)
