# Recording and replay: log formats (unit, label replay), third-party readers, bus round trips, fuzzing.
wmr_add_gtest(wmr_test_canlog LABELS replay SOURCES test_canlog.cpp LIBS wmr_canlog)
