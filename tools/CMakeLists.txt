# Host-side tools around the system: recording, replay, reports, plots.
foreach(dir canlog record replay plot campaign tune)  # rec: CAN log formats, wmr-record, wmr-replay; plot: wmr-sim plots; campaign: wmr-campaign; tune: wmr-tune
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
