thermoform_component_tests(base LIBS thermoform::base)
