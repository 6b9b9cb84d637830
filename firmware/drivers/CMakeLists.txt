# Driver profiles: the seam between FirmwareCycle and the motor drivers' protocols.
# Built under the firmware rules (no heap, no exceptions). One file per profile.
add_library(wmr_drivers STATIC native_profile.cpp vesc_profile.cpp cia402_profile.cpp cia402_sdo_client.cpp
            driver_classify.cpp cia402_nmt_master.cpp cia402_heartbeat.cpp cia402_emcy.cpp)
target_include_directories(wmr_drivers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_drivers PUBLIC wmr_hal_protocol wmr_secoc)
wmr_firmware_target(wmr_drivers)
