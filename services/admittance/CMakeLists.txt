add_executable(tandem-admittance main.cpp)
target_link_libraries(tandem-admittance PRIVATE tandem_runtime)
