# Wheel odometry (firmware/localisation/) and the pose source: unit tests, the closed loop on odometry per
# driver profile (lockstep over the UDP bus in a private network namespace), the external pose sender
# (tools/localisation), and the exit statuses 4 / 5. Label: odometry.
wmr_add_gtest(wmr_test_odometry LABELS "unit;odometry" SOURCES odometry_test.cpp LIBS wmr_runtime wmr_sim)
