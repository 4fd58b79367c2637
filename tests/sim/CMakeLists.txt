thermoform_component_tests(sim LIBS thermoform::sim_internals)
