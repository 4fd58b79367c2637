thermoform_add_test(test_protocol_unit LABEL unit
  SOURCES version_test.cpp
  LIBS thermoform::protocol)
