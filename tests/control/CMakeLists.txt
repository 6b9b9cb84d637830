# Unit tests of the control core (firmware/control), one file per module.
foreach(module saturation lookahead_output trajectory sofbc ofbc tracking_controller)
  wmr_add_gtest(wmr_test_${module} LABELS unit SOURCES ${module}_test.cpp LIBS wmr_firmware)
endforeach()

# Everything that goes into the robot's program must need no heap and no exception machinery (undefined
# symbols): every static library of this project that wmr-firmware links (derived from the target, so a new
# library is covered automatically: control core, runtime, supervisor, hal/can, hal/clock, hal/protocol)
# and wmr-firmware's own objects. Without the wmr-firmware target (no bus backends) the control core alone.
if(TARGET wmr-firmware)
  wmr_static_link_closure(wmr-firmware WMR_ROBOT_LIBS)
  set(WMR_FIRMWARE_LIBS $<TARGET_OBJECTS:wmr-firmware>)
  foreach(lib IN LISTS WMR_ROBOT_LIBS)
    list(APPEND WMR_FIRMWARE_LIBS $<TARGET_FILE:${lib}>)
  endforeach()
  message(STATUS "firmware_no_heap_no_exceptions checks: wmr-firmware objects, ${WMR_ROBOT_LIBS}")
else()
  set(WMR_FIRMWARE_LIBS $<TARGET_FILE:wmr_firmware>)
endif()
# The robot configuration's parser, Debian's libinih.a (an imported library, so not in the closure above), is
# checked too: its ini.c.o references malloc/realloc/free only on its heap line-buffer path (ini_use_stack =
# false), which firmware/config never selects; exactly those three are allowed, in that member only. Zero heap
# at run time: tests/cross heap_count_test (AllocCounter.LoadingAConfigurationAllocatesNothing).
set(WMR_NO_HEAP_ALLOW "")
if(TARGET wmr_inih)
  list(APPEND WMR_FIRMWARE_LIBS ${WMR_INIH_LIBRARY})
  set(WMR_NO_HEAP_ALLOW --allow ini.c.o:malloc,realloc,free)
endif()
add_test(NAME firmware_no_heap_no_exceptions
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap_symbols.sh ${CMAKE_NM} ${WMR_NO_HEAP_ALLOW} ${WMR_FIRMWARE_LIBS}
  COMMAND_EXPAND_LISTS)
set_tests_properties(firmware_no_heap_no_exceptions PROPERTIES LABELS "unit;fault")
