# Firmware unit and integration tests.
auv_add_gtest(NAME auv_firmware_unit_tests
  SOURCES
    allocation_test.cpp
    sensor_frontend_test.cpp
    mode_manager_test.cpp
    config_test.cpp
    firmware_loop_test.cpp
  LIBS auv_firmware)

# Separate executable: auv_test_support replaces the global allocation functions.
auv_add_gtest(NAME auv_firmware_alloc_tests
  SOURCES alloc_free_test.cpp
  LIBS auv_firmware auv_test_support)
