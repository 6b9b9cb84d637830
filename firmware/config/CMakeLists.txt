# The robot configuration: RobotConfig, its key table and the INI loader (firmware rules).
# Parser: inih from Debian's libinih-dev, linked statically (libinih.a) for the target architecture:
# /usr/lib/x86_64-linux-gnu/libinih.a on the host, /usr/lib/aarch64-linux-gnu/libinih.a (libinih-dev:arm64,
# Debian multiarch) in the aarch64 cross build. Searched outside the cross sysroot on purpose (multiarch
# libraries live in /usr/lib/<triple>). ini.h is architecture-independent; it is copied into the build tree
# so that the cross build does not put the host's /usr/include on its include path.
set(_wmr_inih_triple ${CMAKE_LIBRARY_ARCHITECTURE})
if(CMAKE_CROSSCOMPILING OR NOT _wmr_inih_triple)
  set(_wmr_inih_triple ${CMAKE_SYSTEM_PROCESSOR}-linux-gnu)
endif()
find_library(WMR_INIH_LIBRARY NAMES libinih.a PATHS /usr/lib/${_wmr_inih_triple}
             NO_DEFAULT_PATH NO_CMAKE_FIND_ROOT_PATH)
find_file(WMR_INIH_HEADER ini.h PATHS /usr/include NO_DEFAULT_PATH NO_CMAKE_FIND_ROOT_PATH)
if(NOT WMR_INIH_LIBRARY OR NOT WMR_INIH_HEADER)
  message(FATAL_ERROR "libinih.a for ${_wmr_inih_triple} not found: scripts/install-deps.sh installs libinih-dev "
                      "(and libinih-dev:arm64 for the aarch64 preset)")
endif()
configure_file(${WMR_INIH_HEADER} ${CMAKE_CURRENT_BINARY_DIR}/inih/ini.h COPYONLY)
add_library(wmr_inih STATIC IMPORTED GLOBAL)
set_target_properties(wmr_inih PROPERTIES IMPORTED_LOCATION ${WMR_INIH_LIBRARY}
                      INTERFACE_INCLUDE_DIRECTORIES ${CMAKE_CURRENT_BINARY_DIR}/inih)
message(STATUS "inih: ${WMR_INIH_LIBRARY}")

# waypoint_file.cpp: [trajectory] kind = waypoints, the waypoint CSV -> the program's one spline, feasibility.
add_library(wmr_config STATIC robot_config.cpp waypoint_file.cpp options.cpp)
target_include_directories(wmr_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(wmr_config PUBLIC wmr_firmware wmr_supervisor wmr_hal_util PRIVATE wmr_inih)
wmr_firmware_target(wmr_config)
