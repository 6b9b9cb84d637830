# Size and stack report of the code that runs on the robot:
#   cmake --build <build dir> --target size-report     -> <build dir>/size-report.{txt,json}
# Firmware targets are those built under the firmware rules (wmr_firmware_target(): -fno-rtti), found
# anywhere in the tree once every directory is configured. The report gives .text/.data/.bss of each
# firmware library and executable (binutils size of the target), the worst stack frames (-fstack-usage)
# and the worst call chains (-fcallgraph-info=su), and the test size_report_stack_budget fails when a
# frame exceeds WMR_STACK_FRAME_LIMIT_BYTES or is unbounded (VLA/alloca). Script: tools/size-report/.
option(WMR_STACK_USAGE "Compile firmware targets with -fstack-usage -fcallgraph-info=su (for size-report)"
       ${CMAKE_CROSSCOMPILING})
set(WMR_STACK_FRAME_LIMIT_BYTES 4096 CACHE STRING "Largest stack frame size-report accepts for one firmware function")

if(CMAKE_CROSSCOMPILING)
  # binutils of the target: aarch64-linux-gnu-size next to aarch64-linux-gnu-g++
  string(REGEX REPLACE "g\\+\\+$" "size" _wmr_size_guess "${CMAKE_CXX_COMPILER}")
  find_program(WMR_SIZE_TOOL NAMES ${_wmr_size_guess} ${CMAKE_LIBRARY_ARCHITECTURE}-size size)
else()
  find_program(WMR_SIZE_TOOL size)
endif()

function(_wmr_collect_firmware_targets dir out)
  set(found)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(type ${t} TYPE)
    get_target_property(opts ${t} COMPILE_OPTIONS)
    if(type MATCHES "^(STATIC_LIBRARY|EXECUTABLE|OBJECT_LIBRARY)$" AND "-fno-rtti" IN_LIST opts)
      list(APPEND found ${t})
    endif()
  endforeach()
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub IN LISTS subdirs)
    _wmr_collect_firmware_targets(${sub} sub_found)
    list(APPEND found ${sub_found})
  endforeach()
  set(${out} ${found} PARENT_SCOPE)
endfunction()

function(_wmr_size_report_setup)
  _wmr_collect_firmware_targets(${CMAKE_SOURCE_DIR} fw_targets)
  if(NOT fw_targets OR NOT WMR_SIZE_TOOL)
    message(STATUS "size-report: no firmware targets or no size tool, target skipped")
    return()
  endif()
  find_program(WMR_PYTHON3_FOR_REPORT python3 HINTS /usr/bin REQUIRED)
  set(manifest ${CMAKE_BINARY_DIR}/size-report-inputs.txt)
  set(lines)
  foreach(t IN LISTS fw_targets)
    if(WMR_STACK_USAGE)
      target_compile_options(${t} PRIVATE -fstack-usage -fcallgraph-info=su)
      # ccache (4.7) restores the .su of a cache hit but not the .ci: compile these targets directly.
      set_property(TARGET ${t} PROPERTY CXX_COMPILER_LAUNCHER "")
      set_property(TARGET ${t} PROPERTY C_COMPILER_LAUNCHER "")
    endif()
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "OBJECT_LIBRARY")
      string(APPEND lines "objects\t${t}\t\t$<JOIN:$<TARGET_OBJECTS:${t}>,\t>\n")
    else()
      string(APPEND lines "${type}\t${t}\t$<TARGET_FILE:${t}>\t$<JOIN:$<TARGET_OBJECTS:${t}>,\t>\n")
    endif()
  endforeach()
  file(GENERATE OUTPUT ${manifest} CONTENT "${lines}")
  set(report_cmd ${WMR_PYTHON3_FOR_REPORT} ${PROJECT_SOURCE_DIR}/tools/size-report/size_report.py
      --size ${WMR_SIZE_TOOL} --inputs ${manifest} --arch ${CMAKE_SYSTEM_PROCESSOR}
      --build-type "${CMAKE_BUILD_TYPE}" --max-frame ${WMR_STACK_FRAME_LIMIT_BYTES})
  if(NOT WMR_STACK_USAGE)
    list(APPEND report_cmd --no-stack)
  endif()
  add_custom_target(size-report
    COMMAND ${report_cmd} --out ${CMAKE_BINARY_DIR}/size-report
    DEPENDS ${fw_targets}
    COMMENT "Firmware size and stack report -> ${CMAKE_BINARY_DIR}/size-report.txt"
    VERBATIM)
  if(WMR_BUILD_TESTS AND WMR_STACK_USAGE)
    add_test(NAME size_report_stack_budget COMMAND ${report_cmd} --check-only)
    set(labels unit)
    if(CMAKE_CROSSCOMPILING)
      list(APPEND labels cross)
    endif()
    set_tests_properties(size_report_stack_budget PROPERTIES LABELS "${labels}")
  endif()
endfunction()

cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL _wmr_size_report_setup)
