add_executable(tandem-attitude-ctrl main.cpp)
target_link_libraries(tandem-attitude-ctrl PRIVATE tandem_runtime)
