add_executable(tandem-sim main.cpp)
target_link_libraries(tandem-sim PRIVATE tandem_outputs tandem_config CLI11::CLI11)
