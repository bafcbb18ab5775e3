# tandem-monitor (docs/monitoring.md): `tandem monitor ...` runs it.
add_executable(tandem-monitor main.cpp session.cpp list.cpp hz.cpp echo.cpp latency.cpp health.cpp)
target_link_libraries(tandem-monitor PRIVATE tandem_runtime nlohmann_json::nlohmann_json CLI11::CLI11)
