add_executable(tandem-position-ctrl main.cpp)
target_link_libraries(tandem-position-ctrl PRIVATE tandem_runtime)
