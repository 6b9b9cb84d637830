# wmr-campaign: perturbed closed-loop runs on all cores, shards and their merge.
# The spec is the robot configuration (firmware/config, wmr_config: inih) plus [campaign] [perturb] ...
add_library(wmr_campaign STATIC campaign_spec.cpp campaign.cpp quantile_sketch.cpp)
target_include_directories(wmr_campaign PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_campaign PUBLIC wmr_sim wmr_config wmr_inih)
wmr_host_target(wmr_campaign)

find_package(Threads REQUIRED)
add_executable(wmr-campaign wmr_campaign_main.cpp)
target_link_libraries(wmr-campaign PRIVATE wmr_campaign Threads::Threads)
target_compile_definitions(wmr-campaign PRIVATE WMR_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/plot/plot_run.py"
                           WMR_CAMPAIGN_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/campaign/plot_campaign.py")
wmr_host_target(wmr-campaign)
