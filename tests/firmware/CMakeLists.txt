# Firmware unit and integration tests.
auv_add_gtest(NAME auv_firmware_unit_tests
  SOURCES
    allocation_test.cpp
    sensor_frontend_test.cpp
    mode_manager_test.cpp
    config_test.cpp
  LIBS auv_firmware)
