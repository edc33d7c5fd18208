# control/: pure control laws and references. Depends on Eigen only; no I/O, clocks, heap or
# exceptions on any path called per step.
add_library(auv_control STATIC)
file(GLOB _auv_control_src CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
target_sources(auv_control PRIVATE ${_auv_control_src})
target_include_directories(auv_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(auv_control PUBLIC Eigen3::Eigen)
target_compile_options(auv_control PRIVATE -fno-exceptions)
auv_warnings(auv_control)
