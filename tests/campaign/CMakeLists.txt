# wmr-campaign (issue 13): determinism, shards, zero spread == wmr-sim, strict spec errors, outputs read
# back by strict readers. Label campaign; each check runs a few 3-4 s campaigns (a second or two).
if(TARGET wmr_campaign)
  wmr_add_gtest(wmr_test_campaign LABELS "unit;campaign" SOURCES campaign_test.cpp LIBS wmr_campaign)
endif()
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND AND TARGET wmr-campaign AND TARGET wmr-sim AND NOT CMAKE_CROSSCOMPILING)
  foreach(check run_alone jobs shards zero_spread bad_specs strict_outputs merge_rejects)
    add_test(NAME campaign_${check}
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/campaign_check.py
              --campaign $<TARGET_FILE:wmr-campaign> --sim $<TARGET_FILE:wmr-sim>
              --work ${CMAKE_CURRENT_BINARY_DIR}/work ${check})
    set_tests_properties(campaign_${check} PROPERTIES LABELS campaign TIMEOUT 300)
  endforeach()
endif()
