# Cross-build shim for toml++: Debian's libtomlplusplus is a compiled x86-64 library, so cross
# builds use toml++ in its header-only mode (TOML_HEADER_ONLY=1) from the host's
# /usr/include/toml++. Only that directory is exposed, through a staging directory holding one
# symlink, so the host's other headers never reach the cross compiler.
if(NOT EXISTS /usr/include/toml++/toml.h)
  set(tomlplusplus_FOUND FALSE)
  set(tomlplusplus_NOT_FOUND_MESSAGE "/usr/include/toml++/toml.h missing: install libtomlplusplus-dev")
  return()
endif()
if(NOT TARGET tomlplusplus::tomlplusplus)
  set(_auv_stage ${CMAKE_BINARY_DIR}/_auv_cross_include/tomlplusplus)
  file(MAKE_DIRECTORY ${_auv_stage})
  file(CREATE_LINK /usr/include/toml++ ${_auv_stage}/toml++ SYMBOLIC)
  add_library(tomlplusplus::tomlplusplus INTERFACE IMPORTED)
  set_target_properties(tomlplusplus::tomlplusplus PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES ${_auv_stage}
    INTERFACE_COMPILE_DEFINITIONS TOML_HEADER_ONLY=1)
  target_compile_features(tomlplusplus::tomlplusplus INTERFACE cxx_std_17)
  unset(_auv_stage)
endif()
set(tomlplusplus_FOUND TRUE)
