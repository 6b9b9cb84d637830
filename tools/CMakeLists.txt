# Host-side tools around the system: recording, replay, reports, plots.
foreach(dir canlog record replay)  # rec: CAN log formats, wmr-record, wmr-replay
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
