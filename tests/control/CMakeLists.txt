# Unit tests of the control core (firmware/control), one file per module.
foreach(module saturation lookahead_output trajectory sofbc ofbc tracking_controller)
  wmr_add_gtest(wmr_test_${module} LABELS unit SOURCES ${module}_test.cpp LIBS wmr_firmware)
endforeach()

# The firmware libraries must need no heap and no exception machinery (undefined symbols).
set(WMR_FIRMWARE_LIBS $<TARGET_FILE:wmr_firmware>)
add_test(NAME firmware_no_heap_no_exceptions
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap_symbols.sh ${CMAKE_NM} ${WMR_FIRMWARE_LIBS})
set_tests_properties(firmware_no_heap_no_exceptions PROPERTIES LABELS unit)
