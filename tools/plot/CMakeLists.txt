# Plots of wmr-sim runs (plot_run.py, Debian's python3-matplotlib). A smoke test runs a short fig3
# simulation with --plots when python3 and matplotlib are present.
if(WMR_BUILD_TESTS AND TARGET wmr-sim AND EXISTS /usr/bin/python3)
  execute_process(COMMAND /usr/bin/python3 -c "import matplotlib" RESULT_VARIABLE WMR_HAVE_MPL
                  OUTPUT_QUIET ERROR_QUIET)
  if(WMR_HAVE_MPL EQUAL 0)
    include(WmrTesting)
    wmr_target_runner(wmr-sim sim_runner)  # through qemu in a cross build
    set(out ${CMAKE_CURRENT_BINARY_DIR}/plot_smoke)
    add_test(NAME wmr_sim_plot_smoke
      COMMAND sh -c "rm -rf '${out}' && '${sim_runner}' --scenario fig3 --tf 4 --quiet --plots --out '${out}' && for f in xy errors controls theta_hat track_errors velocities overview; do test -s '${out}/'$f.png || exit 1; done")
    set_tests_properties(wmr_sim_plot_smoke PROPERTIES LABELS unit)
  endif()
endif()
