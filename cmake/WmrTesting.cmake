# wmr_add_gtest(<name> LABELS <labels...> SOURCES <files...> LIBS <targets...>)
# One GoogleTest executable; every TEST becomes a CTest entry carrying the given labels.
function(wmr_add_gtest name)
  cmake_parse_arguments(ARG "" "" "LABELS;SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  wmr_host_target(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABELS}"
    DISCOVERY_TIMEOUT 60)
endfunction()

# wmr_target_runner(<target> <out-var>): a small wrapper script that runs the target's program, through
# CMAKE_CROSSCOMPILING_EMULATOR in a cross build (qemu-aarch64) and directly on the host, for tests whose
# COMMAND is a script that calls the program (add_test only prefixes the emulator to a target COMMAND).
function(wmr_target_runner tgt out_var)
  set(runner ${CMAKE_CURRENT_BINARY_DIR}/run-${tgt})
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " emulator)
  file(GENERATE OUTPUT ${runner}
    CONTENT "#!/bin/sh\nexec ${emulator} '$<TARGET_FILE:${tgt}>' \"$@\"\n"
    FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  set(${out_var} ${runner} PARENT_SCOPE)
endfunction()
