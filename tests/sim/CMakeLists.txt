thermoform_add_test(test_sim_unit LABEL unit
  SOURCES version_test.cpp
  LIBS thermoform::sim)
