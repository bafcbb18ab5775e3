# tandem-monitor (docs/monitoring.md): `tandem monitor ...` runs it.
find_package(Boost 1.74 REQUIRED)   # Boost.Beast (header-only): the Foxglove WebSocket server
add_executable(tandem-monitor main.cpp session.cpp list.cpp hz.cpp echo.cpp latency.cpp health.cpp foxglove.cpp)
target_link_libraries(tandem-monitor PRIVATE tandem_runtime tandem_record nlohmann_json::nlohmann_json CLI11::CLI11
                      Boost::headers Threads::Threads)
