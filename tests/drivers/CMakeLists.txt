thermoform_add_test(test_drivers_unit LABEL unit
  SOURCES version_test.cpp
  LIBS thermoform::drivers)
