# hal/protocol: the wire protocol. wmr.dbc is the single source; wmr_protocol.hpp mirrors it as a constexpr
# table and tests/hal/protocol_dbc_check.py (CTest wmr_protocol_dbc_canmatrix) checks the two agree.
add_library(wmr_hal_protocol STATIC wmr_protocol.cpp)
target_include_directories(wmr_hal_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_hal_protocol PUBLIC wmr_hal_can_frame)
wmr_firmware_target(wmr_hal_protocol)
set(WMR_PROTOCOL_DBC ${CMAKE_CURRENT_SOURCE_DIR}/wmr.dbc CACHE INTERNAL "The wire protocol's DBC file")
