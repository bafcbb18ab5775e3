# tandem-bench-raw-fastdds: the raw Fast DDS baseline of `tandem bench` (docs/benchmarks.md).
# It uses the backend's own fastddsgen types and its profile code (loopback only), so that it
# differs from the bus path only by the bus layer.
# Only the generated code of PlantState (plant.idl includes common.idl).
add_executable(tandem-bench-raw-fastdds raw_pingpong.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../src/profiles.cpp
               ${gen_dir}/plant.cxx ${gen_dir}/plantPubSubTypes.cxx ${gen_dir}/common.cxx ${gen_dir}/commonPubSubTypes.cxx)
set_source_files_properties(${gen_dir}/plant.cxx ${gen_dir}/plantPubSubTypes.cxx ${gen_dir}/common.cxx
  ${gen_dir}/commonPubSubTypes.cxx PROPERTIES GENERATED TRUE COMPILE_OPTIONS "-Wno-unused-parameter;-Wno-unused-variable")
target_include_directories(tandem-bench-raw-fastdds PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/../src ${gen_dir} ${TANDEM_SOURCE_DIR}/tools/bench/include
  $<TARGET_PROPERTY:tandem_bus,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(tandem-bench-raw-fastdds PRIVATE fastrtps fastcdr Threads::Threads)
# The generated sources come from the plugin's custom commands (parent directory).
add_dependencies(tandem-bench-raw-fastdds tandem_bus_fastdds)
