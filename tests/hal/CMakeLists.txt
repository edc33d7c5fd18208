# hal/ unit tests: buses, candump files and the frame log, clock, real-time set-up, the log thread,
# the stop signal, text files and the OS entropy source.
auv_add_gtest(NAME test_hal
  SOURCES virtual_bus_test.cpp candump_log_test.cpp clock_test.cpp socketcan_host_test.cpp
          realtime_test.cpp spsc_ring_test.cpp text_file_test.cpp log_thread_test.cpp
          stop_signal_test.cpp random_test.cpp
  LIBS auv_hal)
target_compile_definitions(test_hal PRIVATE AUV_DOCS_LOGS_DIR="${PROJECT_SOURCE_DIR}/docs/logs")

