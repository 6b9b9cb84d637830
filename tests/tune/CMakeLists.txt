# wmr-tune (label tune): determinism, common random numbers, constraints, a too-small budget, bad input.
# Each runs a 12-evaluation tuning of a 4-run, 30 s campaign (about a second).
if(TARGET wmr-tune AND TARGET wmr-campaign AND TARGET wmr-sim AND NOT CMAKE_CROSSCOMPILING)
  foreach(check determinism common_random_numbers constraints small_budget bad_input)
    add_test(NAME tune_${check}
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tune_check.py --tune $<TARGET_FILE:wmr-tune>
              --campaign $<TARGET_FILE:wmr-campaign> --sim $<TARGET_FILE:wmr-sim> --work ${CMAKE_CURRENT_BINARY_DIR}/work
              ${check})
    set_tests_properties(tune_${check} PROPERTIES LABELS tune TIMEOUT 300)
  endforeach()
endif()
