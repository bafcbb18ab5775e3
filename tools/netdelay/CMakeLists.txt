# tandem-netdelay: link delay, jitter and loss through the kernel's NFQUEUE, for hosts whose
# kernel has no netem qdisc (tools/tandem_cli/netns.py falls back to it). Linux only; raw
# netlink, no extra library.
add_executable(tandem-netdelay main.cpp)
target_link_libraries(tandem-netdelay PRIVATE tandem_cli)
set_target_properties(tandem-netdelay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
