# Test suites: one folder per layer, one file per module. Labels: unit, hil, vcan, cross, replay.
include(WmrTesting)

foreach(dir support control hal sim runtime drivers replay cli vcan cross config campaign cia402 tune)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
