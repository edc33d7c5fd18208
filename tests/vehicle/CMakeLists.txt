# tests/vehicle/: the vehicle description: thrust allocation and the [vehicle]/[[thrusters]]
# reader (checked against the firmware's loader on the shipped configs). Builds everywhere.
auv_add_gtest(NAME auv_vehicle_unit_tests
  SOURCES
    allocation_test.cpp
    description_test.cpp
  LIBS auv_vehicle auv_firmware)
target_compile_definitions(auv_vehicle_unit_tests PRIVATE
  AUV_FW_CONFIG_DIR="${PROJECT_SOURCE_DIR}/firmware/config")
