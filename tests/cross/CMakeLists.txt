# Checks of the cross build (issue 6), also built on the host:
#  - zero heap use in the running loop (wmr_test_heap_count, label unit: host and target);
#  - the same closed loop on the host and on the target agrees to 1e-9 relative (cross builds only:
#    the host programs come from a host sub-build, host-reference/, made by ExternalProject).
# Label `cross`: runs in the cross build (target programs under qemu-aarch64); ctest --preset aarch64
# runs the labels unit and cross.

# Zero heap in the running loop, counted by tests/support's wmr_test_alloc_counter.
set(heap_sources heap_count_test.cpp)
set(heap_libs wmr_firmware wmr_test_alloc_counter)
if(TARGET wmr_runtime)  # the firmware's 50 Hz cycle (firmware/runtime), when it exists
  list(APPEND heap_sources heap_count_runtime_test.cpp)
  list(APPEND heap_libs wmr_runtime)
endif()
if(TARGET wmr_config)  # the robot configuration's loader (inih)
  list(APPEND heap_sources heap_count_config_test.cpp)
  list(APPEND heap_libs wmr_config)
endif()
set(heap_labels unit)
if(CMAKE_CROSSCOMPILING)
  list(APPEND heap_labels cross)
endif()
if(TARGET wmr_test_alloc_counter)  # not under sanitizers (they own malloc)
  wmr_add_gtest(wmr_test_heap_count LABELS ${heap_labels} SOURCES ${heap_sources} LIBS ${heap_libs})
  target_compile_definitions(wmr_test_heap_count PRIVATE WMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# Programs that write every signal of a closed loop as hex floats, for the host-vs-target comparison.
# Built in cross builds and in their host-reference sub-build only.
option(WMR_CROSS_HOST_REFERENCE "Build the host side of the host-vs-target comparison (set by cross builds)" OFF)
if(NOT (CMAKE_CROSSCOMPILING OR WMR_CROSS_HOST_REFERENCE))
  return()
endif()

add_executable(wmr_cross_closed_loop closed_loop_dump.cpp)
wmr_host_target(wmr_cross_closed_loop)
target_link_libraries(wmr_cross_closed_loop PRIVATE wmr_firmware)
add_executable(wmr_cross_libm_probe libm_probe.cpp)
wmr_host_target(wmr_cross_libm_probe)
set(wmr_cross_programs wmr_cross_closed_loop wmr_cross_libm_probe)
if(TARGET wmr_sim)
  add_executable(wmr_cross_sim_dump sim_dump.cpp)
  wmr_host_target(wmr_cross_sim_dump)
  target_link_libraries(wmr_cross_sim_dump PRIVATE wmr_sim)
  list(APPEND wmr_cross_programs wmr_cross_sim_dump)
endif()
if(TARGET wmr-sim)
  list(APPEND wmr_cross_programs wmr-sim)
endif()

if(NOT CMAKE_CROSSCOMPILING)
  return()
endif()

# Host reference: the same sources configured for the host, only the comparison programs built.
include(ExternalProject)
set(WMR_HOST_REFERENCE_DIR ${CMAKE_BINARY_DIR}/host-reference)
set(host_build_targets)
foreach(t IN LISTS wmr_cross_programs)
  list(APPEND host_build_targets --target ${t})
endforeach()
ExternalProject_Add(wmr_host_reference
  SOURCE_DIR ${PROJECT_SOURCE_DIR}
  BINARY_DIR ${WMR_HOST_REFERENCE_DIR}
  CMAKE_ARGS -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE} -DWMR_BUILD_BENCH=OFF -DWMR_BUILD_TESTS=ON
             -DWMR_BUILD_HOST_TOOLS=ON -DWMR_STATIC=OFF -DWMR_CROSS_HOST_REFERENCE=ON
  BUILD_COMMAND ${CMAKE_COMMAND} --build <BINARY_DIR> ${host_build_targets}
  INSTALL_COMMAND ""
  BUILD_ALWAYS TRUE)

find_program(WMR_PYTHON3 python3 HINTS /usr/bin REQUIRED)
# The two builds are bit-identical today (glibc's libm agrees on both; -ffp-contract=off and
# -U__ARM_FEATURE_FMA in cmake/WmrFlags.cmake): keep it that way unless deliberately relaxed to 1e-9.
option(WMR_CROSS_REQUIRE_BIT_IDENTICAL "host-vs-target comparisons fail on any difference, not only > 1e-9" ON)
set(compare_dir ${CMAKE_CURRENT_BINARY_DIR}/compare)
file(MAKE_DIRECTORY ${compare_dir})

# host program path inside host-reference/ (same layout as this build tree)
function(wmr_host_program out target)
  get_target_property(dir ${target} BINARY_DIR)
  file(RELATIVE_PATH rel ${CMAKE_BINARY_DIR} ${dir})
  set(${out} ${WMR_HOST_REFERENCE_DIR}/${rel}/${target} PARENT_SCOPE)
endfunction()

# wmr_cross_compare(<name> PROGRAM <target> ARGS <args, @OUT@ = output> OUTPUTS <files under @OUT@>)
# Three tests: <name>.host (host-reference program), <name>.target (this build's program, run under the
# emulator), <name>.compare (compare_runs.py on every output file, 1e-9 relative).
function(wmr_cross_compare name)
  cmake_parse_arguments(ARG "" "PROGRAM" "ARGS;OUTPUTS" ${ARGN})
  wmr_host_program(host_exe ${ARG_PROGRAM})
  set(compares)
  foreach(side host target)
    set(out ${compare_dir}/${name}.${side})
    string(REPLACE "@OUT@" "${out}" args "${ARG_ARGS}")
    if(side STREQUAL host)
      set(exe ${host_exe})
    else()
      set(exe ${ARG_PROGRAM})  # an executable target: ctest runs it through CMAKE_CROSSCOMPILING_EMULATOR
    endif()
    add_test(NAME ${name}.${side} COMMAND ${exe} ${args})
    set_tests_properties(${name}.${side} PROPERTIES FIXTURES_SETUP ${name} TIMEOUT 300 LABELS cross)
  endforeach()
  set(pairs)
  foreach(o IN LISTS ARG_OUTPUTS)
    string(REPLACE "@OUT@" "${compare_dir}/${name}.host" h "${o}")
    string(REPLACE "@OUT@" "${compare_dir}/${name}.target" t "${o}")
    list(APPEND pairs ${h} ${t})
  endforeach()
  add_test(NAME ${name}.compare
    COMMAND ${CMAKE_COMMAND} -DPYTHON=${WMR_PYTHON3} -DSCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/compare_runs.py
            -DIDENTICAL=${WMR_CROSS_REQUIRE_BIT_IDENTICAL}
            "-DPAIRS=${pairs}" -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_all.cmake)
  set_tests_properties(${name}.compare PROPERTIES FIXTURES_REQUIRED ${name} LABELS cross)
endfunction()

# The C library's math functions on both sides (the usual suspect when logs differ).
wmr_cross_compare(host_vs_target.libm PROGRAM wmr_cross_libm_probe ARGS --out @OUT@.csv OUTPUTS @OUT@.csv)

# The control core with the trivial kinematic plant (no sim/ needed).
foreach(c sofbc ofbc)
  wmr_cross_compare(host_vs_target.closed_loop_${c} PROGRAM wmr_cross_closed_loop
    ARGS --controller ${c} --out @OUT@.csv OUTPUTS @OUT@.csv)
endforeach()

# Paper Scenario 1 through the plant emulator: full-precision dump, and wmr-sim's own log and metrics.
if(TARGET wmr_cross_sim_dump)
  foreach(c sofbc ofbc)
    wmr_cross_compare(host_vs_target.sim_s1_${c}_hex PROGRAM wmr_cross_sim_dump
      ARGS --scenario s1 --controller ${c} --out @OUT@.csv OUTPUTS @OUT@.csv)
  endforeach()
endif()
if(TARGET wmr-sim)
  foreach(c sofbc ofbc)
    wmr_cross_compare(host_vs_target.wmr_sim_s1_${c} PROGRAM wmr-sim
      ARGS --scenario s1 --controller ${c} --quiet --out @OUT@ OUTPUTS @OUT@/log.csv @OUT@/metrics.json)
  endforeach()
endif()

# The CAN runtime on the target: wmr-firmware and wmr-emulator, both aarch64 under qemu-user, as two
# processes in lockstep over the UDP bus (private network namespace), must log byte for byte what the
# host's in-process wmr-sim --wire-quantisation logs. Reuses tests/runtime/hil_check.py through a
# directory of wrappers laid out like a build tree (target programs via the emulator, wmr-sim = host).
# qemu-user 7.2 (Debian 12) answers setsockopt(SO_TIMESTAMPNS) with ENOPROTOOPT; the UDP bus takes kernel
# timestamps as best effort, so the programs run under the emulator (frames then carry no timestamp).
option(WMR_CROSS_HIL "Run wmr-firmware + wmr-emulator (aarch64, qemu) in lockstep over UDP vs host wmr-sim" ON)
find_program(WMR_UNSHARE unshare)
set(hil_check ${PROJECT_SOURCE_DIR}/tests/runtime/hil_check.py)
if(WMR_CROSS_HIL AND WMR_UNSHARE AND EXISTS ${hil_check} AND TARGET wmr-firmware AND TARGET wmr-emulator
   AND TARGET wmr-hil-log AND TARGET wmr-sim)
  set(hil_bin ${CMAKE_CURRENT_BINARY_DIR}/hil-bin)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " emulator_cmd)
  foreach(t wmr-firmware wmr-emulator wmr-hil-log)
    get_target_property(dir ${t} BINARY_DIR)
    file(RELATIVE_PATH rel ${CMAKE_BINARY_DIR} ${dir})
    file(GENERATE OUTPUT ${hil_bin}/${rel}/${t}
      CONTENT "#!/bin/sh\nexec ${emulator_cmd} '$<TARGET_FILE:${t}>' \"$@\"\n"
      FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  endforeach()
  wmr_host_program(host_sim wmr-sim)
  get_target_property(dir wmr-sim BINARY_DIR)
  file(RELATIVE_PATH rel ${CMAKE_BINARY_DIR} ${dir})
  file(GENERATE OUTPUT ${hil_bin}/${rel}/wmr-sim CONTENT "#!/bin/sh\nexec '${host_sim}' \"$@\"\n"
    FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
  add_test(NAME host_vs_target.hil_lockstep_s1
    COMMAND ${WMR_UNSHARE} -n ${WMR_PYTHON3} ${hil_check} lockstep-s1 --bin-dir ${hil_bin}
            --work ${compare_dir}/hil_lockstep_s1)
  set_tests_properties(host_vs_target.hil_lockstep_s1 PROPERTIES LABELS cross TIMEOUT 600)
endif()

# No fused multiply-add instruction in the target's firmware and emulator code: the reason the two
# builds round alike (a new Eigen or a new intrinsic would show up here first, with the function names).
set(fma_libs $<TARGET_FILE:wmr_firmware>)
foreach(lib wmr_supervisor wmr_runtime wmr_sim)
  if(TARGET ${lib})
    list(APPEND fma_libs $<TARGET_FILE:${lib}>)
  endif()
endforeach()
add_test(NAME cross_no_fma_instructions
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_no_fma.sh ${CMAKE_OBJDUMP} ${fma_libs})
set_tests_properties(cross_no_fma_instructions PROPERTIES LABELS cross)
