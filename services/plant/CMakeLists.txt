add_executable(tandem-plant main.cpp)
target_link_libraries(tandem-plant PRIVATE tandem_runtime)
