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
# tune_slurm: wmr-tune --slurm 2 on the private one-node cluster of tests/campaign/slurm_cluster.sh: each of
# the 14 evaluations an array job + merge job through tools/campaign/slurm/submit.sh, the outputs equal the
# local run's byte for byte; a failing submit.sh fails the run (about a minute; root only, else skipped).
if(TARGET wmr-tune AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME tune_slurm
    COMMAND ${PROJECT_SOURCE_DIR}/tests/campaign/slurm_cluster.sh ${CMAKE_CURRENT_SOURCE_DIR}/slurm_tune_check.sh
            $<TARGET_FILE:wmr-tune>)
  set_tests_properties(tune_slurm PROPERTIES LABELS "slurm;tune" SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL ON)
endif()
