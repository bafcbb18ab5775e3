# tandem-bench-raw-cyclonedds: the raw Cyclone DDS baseline of `tandem bench` (docs/benchmarks.md).
# It uses the backend's own generated type, QoS code and embedded loopback profile, so that it
# differs from the bus path only by the bus layer.
add_executable(tandem-bench-raw-cyclonedds raw_pingpong.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../src/qos.cpp)
target_include_directories(tandem-bench-raw-cyclonedds PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/../src ${CMAKE_CURRENT_BINARY_DIR}/.. ${TANDEM_SOURCE_DIR}/tools/bench/include
  $<TARGET_PROPERTY:tandem_bus,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(tandem-bench-raw-cyclonedds PRIVATE tandem_cyclone_types CycloneDDS::ddsc Threads::Threads)
add_dependencies(tandem-bench-raw-cyclonedds tandem_bus_cyclonedds)
