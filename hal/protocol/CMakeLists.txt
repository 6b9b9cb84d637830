# hal/protocol: the wire protocol. wmr.dbc is the single source; wmr_protocol.hpp mirrors it as a constexpr
# table and tests/hal/protocol_dbc_check.py (CTest wmr_protocol_dbc_canmatrix) checks the two agree.
add_library(wmr_hal_protocol STATIC wmr_protocol.cpp)
target_include_directories(wmr_hal_protocol PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_hal_protocol PUBLIC wmr_hal_can_frame)
wmr_firmware_target(wmr_hal_protocol)
set(WMR_PROTOCOL_DBC ${CMAKE_CURRENT_SOURCE_DIR}/wmr.dbc CACHE INTERNAL "The wire protocol's DBC file")

# secoc.cpp: the optional authenticated command mode ([security] auth = cmac): CMAC-AES128 from Debian's
# libnettle (nettle-dev; nettle-dev:arm64 for the aarch64 preset), linked statically like inih: libnettle.a
# of the target architecture from /usr/lib/<triple> (Debian multiarch), nettle's headers copied into the
# build tree so that the cross build does not put the host's /usr/include on its include path.
set(_wmr_nettle_triple ${CMAKE_LIBRARY_ARCHITECTURE})
if(CMAKE_CROSSCOMPILING OR NOT _wmr_nettle_triple)
  set(_wmr_nettle_triple ${CMAKE_SYSTEM_PROCESSOR}-linux-gnu)
endif()
find_library(WMR_NETTLE_LIBRARY NAMES libnettle.a PATHS /usr/lib/${_wmr_nettle_triple}
             NO_DEFAULT_PATH NO_CMAKE_FIND_ROOT_PATH)
if(NOT WMR_NETTLE_LIBRARY OR NOT EXISTS /usr/include/nettle/cmac.h)
  message(FATAL_ERROR "libnettle.a for ${_wmr_nettle_triple} not found: scripts/install-deps.sh installs nettle-dev "
                      "(and nettle-dev:arm64 for the aarch64 preset)")
endif()
file(GLOB _wmr_nettle_headers /usr/include/nettle/*.h)
file(COPY ${_wmr_nettle_headers} DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/nettle-include/nettle)
add_library(wmr_nettle STATIC IMPORTED GLOBAL)
set_target_properties(wmr_nettle PROPERTIES IMPORTED_LOCATION ${WMR_NETTLE_LIBRARY}
                      INTERFACE_INCLUDE_DIRECTORIES ${CMAKE_CURRENT_BINARY_DIR}/nettle-include)
message(STATUS "nettle: ${WMR_NETTLE_LIBRARY}")
add_library(wmr_secoc STATIC secoc.cpp)
target_include_directories(wmr_secoc PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_secoc PUBLIC wmr_hal_can_frame wmr_nettle)
wmr_firmware_target(wmr_secoc)
