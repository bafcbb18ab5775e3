add_executable(tandem-force-bridge main.cpp)
target_link_libraries(tandem-force-bridge PRIVATE tandem_runtime)
