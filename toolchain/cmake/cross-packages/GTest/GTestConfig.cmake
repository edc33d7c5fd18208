# Cross-build shim: GoogleTest is compiled for the target from /usr/src/googletest by
# AuvCommon.cmake (the host's libgtest is x86-64). This config only confirms those targets exist,
# so find_package(GTest) anywhere in the tree resolves to them.
if(NOT TARGET GTest::gtest OR NOT TARGET GTest::gtest_main)
  set(GTest_FOUND FALSE)
  set(GTest_NOT_FOUND_MESSAGE
      "GTest::gtest is not defined yet: include(AuvCommon) with AUV_BUILD_TESTS=ON first")
  return()
endif()
set(GTest_FOUND TRUE)
