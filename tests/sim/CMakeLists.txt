# The slow cases are whole simulations on two threads each: two of them at once on a 2-core machine
# take each other's cores and double both times, so they run one at a time, beside the other tests.
thermoform_component_tests(sim LIBS thermoform::sim_internals SLOW_RESOURCE_LOCK sheet-simulation)
