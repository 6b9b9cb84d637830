# Package shim used by the cross toolchains (GTest_DIR points here): instead of importing a prebuilt
# GoogleTest, build it for the target from the sources of Debian's googletest package, once per build
# tree. googletest's own CMake defines the GTest::gtest / GTest::gtest_main / GTest::gmock(_main) aliases.
set(WMR_GTEST_SOURCE_DIR /usr/src/googletest CACHE PATH "GoogleTest sources (Debian package googletest)")
if(NOT TARGET GTest::gtest)
  if(NOT EXISTS ${WMR_GTEST_SOURCE_DIR}/CMakeLists.txt)
    set(GTest_FOUND FALSE)
    set(GTest_NOT_FOUND_MESSAGE "no GoogleTest sources at ${WMR_GTEST_SOURCE_DIR} (install Debian's googletest)")
    return()
  endif()
  set(INSTALL_GTEST OFF CACHE BOOL "" FORCE)
  set(BUILD_GMOCK ON CACHE BOOL "" FORCE)
  # Only what the tests link is built (EXCLUDE_FROM_ALL); googletest's warnings are its own business.
  if(CMAKE_VERSION VERSION_GREATER_EQUAL 3.25)
    add_subdirectory(${WMR_GTEST_SOURCE_DIR} ${CMAKE_BINARY_DIR}/_deps/googletest EXCLUDE_FROM_ALL SYSTEM)
  else()
    add_subdirectory(${WMR_GTEST_SOURCE_DIR} ${CMAKE_BINARY_DIR}/_deps/googletest EXCLUDE_FROM_ALL)
  endif()
endif()
set(GTest_FOUND TRUE)
set(GTest_VERSION 1.12.1)
