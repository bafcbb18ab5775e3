add_executable(tandem-allocator main.cpp)
target_link_libraries(tandem-allocator PRIVATE tandem_runtime)
