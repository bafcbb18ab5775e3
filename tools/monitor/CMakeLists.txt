# tandem-monitor (docs/monitoring.md): `tandem monitor ...` and `tandem push` run it.
find_package(Boost 1.74 REQUIRED)   # Boost.Beast (header-only): the Foxglove WebSocket server
# The Foxglove 3D scene, built from samples alone (tests/unit/monitor_scene_test.cpp).
add_library(tandem_monitor_scene STATIC scene.cpp)
target_include_directories(tandem_monitor_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tandem_monitor_scene PUBLIC tandem_control tandem_msgs tandem_bus nlohmann_json::nlohmann_json)
add_executable(tandem-monitor main.cpp session.cpp list.cpp hz.cpp echo.cpp latency.cpp health.cpp foxglove.cpp push.cpp)
target_link_libraries(tandem-monitor PRIVATE tandem_monitor_scene tandem_runtime tandem_record tandem_config
                      nlohmann_json::nlohmann_json CLI11::CLI11 Boost::headers Threads::Threads)
