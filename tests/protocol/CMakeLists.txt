thermoform_component_tests(protocol LIBS thermoform::protocol)
