# Driver profiles (issue 12): label drivers (+ fault for the loss / clamp cases).
if(TARGET wmr_sim_node)
  wmr_add_gtest(vesc_profile_test LABELS drivers SOURCES vesc_profile_test.cpp LIBS wmr_sim_node)
  add_test(NAME fault.vesc_profile COMMAND vesc_profile_test --gtest_filter=VescProfileFault.*)
  set_tests_properties(fault.vesc_profile PROPERTIES LABELS "drivers;fault")
endif()
# vesc.dbc: canmatrix (python3-canmatrix, /usr/bin/python3) decodes the frames our code produced.
if(TARGET wmr_sim_node)
  add_executable(vesc_frames_dump vesc_frames_dump.cpp)
  target_link_libraries(vesc_frames_dump PRIVATE wmr_sim_node)
  wmr_host_target(vesc_frames_dump)
  add_test(NAME drivers.vesc_dbc_canmatrix
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/vesc_dbc_check.py ${PROJECT_SOURCE_DIR}/hal/protocol/vesc.dbc
            $<TARGET_FILE:vesc_frames_dump>)
  set_tests_properties(drivers.vesc_dbc_canmatrix PROPERTIES LABELS drivers)
endif()
