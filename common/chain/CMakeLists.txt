# The control chain as message-in/message-out stages over common/control (no DDS, no I/O).
add_library(tandem_chain STATIC src/stages.cpp src/plant_stage.cpp src/flight_log.cpp src/simulate.cpp src/emergency.cpp src/failsafe.cpp src/lost_uav.cpp src/flight_replay.cpp)
target_include_directories(tandem_chain PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_chain PUBLIC tandem_control tandem_world tandem_msgs)
