thermoform_component_tests(daemon LIBS thermoform::daemon_core)
