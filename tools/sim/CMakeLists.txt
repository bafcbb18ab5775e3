add_executable(tandem-sim main.cpp faults.cpp)
target_link_libraries(tandem-sim PRIVATE tandem_outputs tandem_config tandem_bus tandem_chain tandem_cli)
