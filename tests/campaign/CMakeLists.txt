# Campaign tests (issue 13). campaign_slurm: the Slurm array job of tools/campaign/slurm/ on a private
# one-node cluster (slurm_cluster.sh starts munged, slurmctld and slurmd in a temp dir and stops them);
# the merged runs.csv + summary.json must equal the local run byte for byte. Skipped (77) when not root or
# slurm-wlm/munge are missing (scripts/install-deps.sh installs them; CI runs as root).
if(CMAKE_CROSSCOMPILING)
  return()
endif()
if(TARGET wmr-campaign)
  add_test(NAME campaign_slurm
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/slurm_cluster.sh ${CMAKE_CURRENT_SOURCE_DIR}/slurm_campaign_check.sh
            $<TARGET_FILE:wmr-campaign> ${CMAKE_CURRENT_SOURCE_DIR}/data/slurm_small.ini
            ${PROJECT_SOURCE_DIR}/tools/campaign/slurm/submit.sh 3)
  set_tests_properties(campaign_slurm PROPERTIES LABELS "slurm;campaign" SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
