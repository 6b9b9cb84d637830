# Wheel odometry (firmware/localisation/) and the pose source: unit tests, the closed loop on odometry per
# driver profile (lockstep over the UDP bus in a private network namespace), the external pose sender
# (tools/localisation), and the exit statuses 4 / 5. Label: odometry.
wmr_add_gtest(wmr_test_odometry LABELS "unit;odometry" SOURCES odometry_test.cpp LIBS wmr_runtime wmr_sim)

# The closed loop without a localisation node, the external sender, exit statuses 4 and 5: processes over
# the UDP bus inside a private network namespace (unshare -n), a few seconds each.
find_program(WMR_UNSHARE unshare)
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-hil-log AND TARGET wmr-sim
   AND WMR_UNSHARE)
  foreach(case lockstep-s1-native small-indoor-native small-indoor-vesc small-indoor-cia402 sender wrong-polarity-native wrong-polarity-vesc
          wrong-polarity-cia402 cia402-never-boot
          diverging-gains)
    add_test(NAME odometry_hil_${case}
      COMMAND ${WMR_UNSHARE} -n /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/odometry_hil_check.py ${case}
              --root ${PROJECT_SOURCE_DIR} --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/hil/${case})
    set_tests_properties(odometry_hil_${case} PROPERTIES LABELS "odometry;hil" TIMEOUT 300)
  endforeach()
  # Real time through a python relay: alone, so that the other tests' load does not age its poses.
  set_tests_properties(odometry_hil_sender PROPERTIES RUN_SERIAL ON)
endif()
# Every profile on wheel odometry at 20, 50, 100, 200 and 500 Hz in lockstep through scripts/run-main.sh --config
# (tests/drivers/rates_check.py --pose-source odometry): RUN, never FAULT, log.csv and metrics.json identical
# to wmr-sim's for the profile. 5 runs of 3 s of Scenario 1 per profile (~9 s).
if(NOT CMAKE_CROSSCOMPILING AND TARGET wmr-firmware AND TARGET wmr-emulator AND TARGET wmr-hil-log AND TARGET wmr-sim)
  foreach(profile native vesc cia402)
    add_test(NAME odometry_rates_${profile}
      COMMAND sh ${PROJECT_SOURCE_DIR}/tests/replay/in_netns.sh /usr/bin/python3
              ${PROJECT_SOURCE_DIR}/tests/drivers/rates_check.py ${profile} --pose-source odometry
              --root ${PROJECT_SOURCE_DIR} --bin-dir ${CMAKE_BINARY_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/rates/${profile})
    set_tests_properties(odometry_rates_${profile} PROPERTIES LABELS "odometry;drivers;hil" SKIP_RETURN_CODE 77 TIMEOUT 300)
  endforeach()
endif()
