# The schema-driven config layer and the shared controller/vehicle/trajectory tables.
auv_add_gtest(NAME test_config_schema
  SOURCES config_schema_test.cpp
  LIBS auv_config auv_vehicle)
target_compile_definitions(test_config_schema PRIVATE
  AUV_TEST_FW_TOML="${PROJECT_SOURCE_DIR}/firmware/config/auv-fw.toml"
  AUV_TEST_NODE_TOML="${PROJECT_SOURCE_DIR}/sim_host/can_node/config/sensors_default.toml"
  AUV_TEST_SCENARIO_TOML="${PROJECT_SOURCE_DIR}/sim_host/scenarios/spiral_disturbed_ts50.toml")
