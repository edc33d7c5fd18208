# auv_test_support: shared test utilities (host and cross test builds).
#   alloc_counter.{hpp,cpp}  replaced global operator new/delete + malloc-family counter
#   plant4dof.{hpp,cpp}      a small RK4 4-DOF plant for control tests and benchmarks
# Linking alloc_counter (by calling allocation_count()) replaces the global allocation
# functions of the whole executable.
add_library(auv_test_support STATIC alloc_counter.cpp plant4dof.cpp)
target_include_directories(auv_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(auv_test_support PUBLIC auv_control)
auv_warnings(auv_test_support)
