# The build's identity, fixed at configure time: `git describe --tags --always --dirty` of the source tree
# (or "unknown" outside a git checkout), the build type, the target and the compiler. Written into
# <build>/generated/hal/util/version_info.hpp (template hal/util/version_info.hpp.in), read through
# hal/util/version.hpp by every program's --version. Re-run cmake to refresh it after a commit.
find_package(Git QUIET)
set(WMR_GIT_DESCRIBE "unknown")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --tags --always --dirty
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE wmr_describe OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE wmr_describe_rc ERROR_QUIET)
  if(wmr_describe_rc EQUAL 0 AND NOT wmr_describe STREQUAL "")
    set(WMR_GIT_DESCRIBE "${wmr_describe}")
  endif()
endif()
set(WMR_BUILD_TYPE "${CMAKE_BUILD_TYPE}")
if(WMR_BUILD_TYPE STREQUAL "")
  set(WMR_BUILD_TYPE "none")
endif()
set(WMR_BUILD_TARGET "${CMAKE_SYSTEM_PROCESSOR}-${CMAKE_SYSTEM_NAME}")
if(WMR_STATIC)
  string(APPEND WMR_BUILD_TARGET " static")
endif()
set(WMR_BUILD_COMPILER "${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
configure_file(${PROJECT_SOURCE_DIR}/hal/util/version_info.hpp.in
               ${PROJECT_BINARY_DIR}/generated/hal/util/version_info.hpp @ONLY)
message(STATUS "wmr: version ${PROJECT_VERSION} (git ${WMR_GIT_DESCRIBE}), ${WMR_BUILD_TYPE}, ${WMR_BUILD_TARGET}, ${WMR_BUILD_COMPILER}")
