# Benchmarks (not tests): `tandem bench` (tools/bench/harness.py) measures the raw DDS baseline,
# the bus, the distributed loop and tandem-sim; docs/benchmarks.md holds the figures.

# The bus side of the ping-pong baseline (the raw sides are in common/bus/<vendor>/bench).
add_executable(tandem-bench-bus-pingpong bus_pingpong.cpp)
target_include_directories(tandem-bench-bus-pingpong PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem-bench-bus-pingpong PRIVATE tandem_bus tandem_msgs Threads::Threads)

# Allocation compute time against the number of quadrotors (pure control code).
add_executable(tandem-bench-allocation allocation_bench.cpp)
target_link_libraries(tandem-bench-allocation PRIVATE tandem_control)

# The plant's compute time per step in each world (built-in, DART; docs/worlds.md).
add_executable(tandem-bench-world world_bench.cpp)
target_link_libraries(tandem-bench-world PRIVATE tandem_chain tandem_config tandem_cli)

add_custom_target(bench_sim
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/sim_speed.py --bin ${CMAKE_BINARY_DIR}/bin
          --out ${CMAKE_BINARY_DIR}/bench/sim_speed.json
  COMMAND ${CMAKE_COMMAND} -E echo ""
  DEPENDS tandem-sim
  WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
  COMMENT "tandem-sim speed on the paper mission"
  VERBATIM)
