# wmr-campaign (issue 13): determinism, shards, zero spread == wmr-sim, strict spec errors, outputs read
# back by strict readers. Label campaign; each check runs a few 3-4 s campaigns (a second or two).
if(TARGET wmr_campaign)
  wmr_add_gtest(wmr_test_campaign LABELS "unit;campaign" SOURCES campaign_test.cpp LIBS wmr_campaign)
endif()
find_package(Python3 COMPONENTS Interpreter)
if(Python3_FOUND AND TARGET wmr-campaign AND TARGET wmr-sim AND NOT CMAKE_CROSSCOMPILING)
  foreach(check run_alone jobs shards zero_spread bad_specs strict_outputs merge_rejects window_verdict memory bad_gains)
    add_test(NAME campaign_${check}
      COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/campaign_check.py
              --campaign $<TARGET_FILE:wmr-campaign> --sim $<TARGET_FILE:wmr-sim>
              --work ${CMAKE_CURRENT_BINARY_DIR}/work ${check})
    set_tests_properties(campaign_${check} PROPERTIES LABELS campaign TIMEOUT 300)
  endforeach()
endif()
# Campaign tests (issue 13). campaign_slurm: the Slurm array job of tools/campaign/slurm/ on a private
# one-node cluster (slurm_cluster.sh starts munged, slurmctld and slurmd in a temp dir and stops them);
# the merged runs.csv + summary.json must equal the local run byte for byte. Skipped (77) when not root or
# slurm-wlm/munge are missing (scripts/install-deps.sh installs them; CI runs as root).
if(TARGET wmr-campaign AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME campaign_slurm
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_cluster.sh ${CMAKE_CURRENT_SOURCE_DIR}/slurm_campaign_check.sh
            $<TARGET_FILE:wmr-campaign> ${CMAKE_CURRENT_SOURCE_DIR}/data/slurm_small.ini
            ${PROJECT_SOURCE_DIR}/tools/campaign/slurm/submit.sh 3)
  set_tests_properties(campaign_slurm PROPERTIES LABELS "slurm;campaign" SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
# campaign_plots: tools/campaign/plot_campaign.py on a small campaign writes the three plots, real PNGs.
if(TARGET wmr-campaign AND NOT CMAKE_CROSSCOMPILING AND EXISTS /usr/bin/python3)
  execute_process(COMMAND /usr/bin/python3 -c "import matplotlib" RESULT_VARIABLE WMR_HAVE_MPL OUTPUT_QUIET ERROR_QUIET)
  if(WMR_HAVE_MPL EQUAL 0)
    add_test(NAME campaign_plots
      COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/plot_check.py $<TARGET_FILE:wmr-campaign>
              ${CMAKE_CURRENT_SOURCE_DIR}/data/plot_small.ini ${PROJECT_SOURCE_DIR}/tools/campaign/plot_campaign.py
              ${CMAKE_CURRENT_BINARY_DIR}/plots)
    set_tests_properties(campaign_plots PROPERTIES LABELS "unit;campaign" TIMEOUT 300)
  endif()
endif()
# campaign_report_fresh: campaigns/paper-robustness/REPORT.md's tables equal its summary.json files
# (tools/campaign/make_report.py --check) and every such summary's spec CRC-32 and robot fingerprint equal
# what the current wmr-campaign computes for its spec: a stale committed result fails (a few seconds).
if(TARGET wmr-campaign AND NOT CMAKE_CROSSCOMPILING AND EXISTS /usr/bin/python3)
  add_test(NAME campaign_report_fresh
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_check.py --campaign $<TARGET_FILE:wmr-campaign>
            ${PROJECT_SOURCE_DIR}/campaigns/paper-robustness/REPORT.md)
  set_tests_properties(campaign_report_fresh PROPERTIES LABELS "unit;campaign" TIMEOUT 120)
endif()
