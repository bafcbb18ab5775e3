add_executable(tandem-actuator-agent main.cpp)
target_link_libraries(tandem-actuator-agent PRIVATE tandem_runtime)
