# tests/: GoogleTest suites (one folder per area), benchmarks and the vcan harness.
foreach(_area control protocol hal config vehicle tools sim firmware vcan bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_area}/CMakeLists.txt)
    add_subdirectory(${_area})
  endif()
endforeach()
