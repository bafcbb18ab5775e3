# tandem-monitor (docs/monitoring.md): `tandem monitor ...` and `tandem push` run it.
find_package(Boost 1.74 REQUIRED)   # Boost.Beast (header-only): the Foxglove WebSocket server
add_executable(tandem-monitor main.cpp session.cpp list.cpp hz.cpp echo.cpp latency.cpp health.cpp foxglove.cpp push.cpp)
target_link_libraries(tandem-monitor PRIVATE tandem_scene tandem_runtime tandem_record tandem_config
                      nlohmann_json::nlohmann_json CLI11::CLI11 Boost::headers Threads::Threads)
