# Test suites: one folder per layer, one file per module. Labels: unit, hil, vcan, cross, replay, board.
include(WmrTesting)

foreach(dir support control hal sim runtime drivers replay cli vcan cross config campaign cia402 localisation board tune)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The attacks of a third node on the bus (labels fault;security).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/security/CMakeLists.txt)
  add_subdirectory(security)
endif()
