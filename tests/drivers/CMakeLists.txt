# Driver profiles (issue 12): label drivers (+ fault for the loss / clamp cases).
if(TARGET wmr_sim_node)
  wmr_add_gtest(vesc_profile_test LABELS drivers SOURCES vesc_profile_test.cpp LIBS wmr_sim_node)
  add_test(NAME fault.vesc_profile COMMAND vesc_profile_test --gtest_filter=VescProfileFault.*)
  set_tests_properties(fault.vesc_profile PROPERTIES LABELS "drivers;fault")
endif()
