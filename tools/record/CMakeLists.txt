# wmr-record: bus -> candump -L log and/or pcap, lossless (receive thread + SPSC ring + block writer).
find_package(Threads REQUIRED)
add_executable(wmr-record wmr_record.cpp)
wmr_host_target(wmr-record)
target_link_libraries(wmr-record PRIVATE wmr_canlog wmr_tools_bus Threads::Threads)
