thermoform_add_test(test_daemon_unit LABEL unit
  SOURCES version_test.cpp
  LIBS thermoform::daemon_core)
