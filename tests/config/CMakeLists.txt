# The robot configuration (issue 11): label config (bad input also fault).
if(TARGET wmr_config)
  wmr_add_gtest(config_test LABELS config SOURCES config_test.cpp LIBS wmr_config wmr_runtime)
  target_compile_definitions(config_test PRIVATE WMR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME fault.config_bad_input COMMAND config_test --gtest_filter=BadConfig.*)
  set_tests_properties(fault.config_bad_input PROPERTIES LABELS "config;fault")
endif()
