# What every service and tool shares: outputs, logging, topics and QoS, the service loop.
add_library(tandem_outputs STATIC src/outputs.cpp)
target_include_directories(tandem_outputs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_outputs PUBLIC tandem_chain nlohmann_json::nlohmann_json PRIVATE fmt::fmt)

add_library(tandem_runtime STATIC src/service.cpp src/context.cpp src/options.cpp src/topics.cpp src/scheduling.cpp
            src/state_store.cpp src/flight_record.cpp src/chain_timing.cpp src/service_roster.cpp)
target_include_directories(tandem_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_runtime PUBLIC tandem_outputs tandem_chain tandem_config tandem_bus
                      spdlog::spdlog tandem_cli Threads::Threads)
