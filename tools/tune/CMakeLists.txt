# wmr-tune (tools/tune/README.md): gains for a robot from the campaign engine, NLopt's BOBYQA (Debian
# libnlopt-cxx-dev, the C API of libnlopt). Not built when NLopt is missing.
find_library(WMR_NLOPT_LIB nlopt)
find_path(WMR_NLOPT_INCLUDE nlopt.h)
if(WMR_NLOPT_LIB AND WMR_NLOPT_INCLUDE AND TARGET wmr_campaign)
  find_package(Threads REQUIRED)
  add_executable(wmr-tune wmr_tune_main.cpp slurm_eval.cpp)
  # wmr-tune --slurm submits each evaluation with the campaigns' submit.sh (--slurm-submit: another one).
  target_compile_definitions(wmr-tune PRIVATE WMR_SLURM_SUBMIT="${PROJECT_SOURCE_DIR}/tools/campaign/slurm/submit.sh")
  target_include_directories(wmr-tune PRIVATE ${WMR_NLOPT_INCLUDE})
  target_link_libraries(wmr-tune PRIVATE wmr_campaign ${WMR_NLOPT_LIB} Threads::Threads)
  wmr_host_target(wmr-tune)
else()
  message(STATUS "wmr-tune: NLopt not found (apt-get install libnlopt-cxx-dev): not built")
endif()
