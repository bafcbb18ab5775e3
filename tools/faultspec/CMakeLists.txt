# tandem-faultspec: the fault grammar's one parser (bus::parse_fault_spec) on the command line,
# for the runner (tools/tandem_cli/fault.py) and for people: specs in, the parsed plan as JSON out.
add_executable(tandem-faultspec main.cpp)
target_link_libraries(tandem-faultspec PRIVATE tandem_bus nlohmann_json::nlohmann_json tandem_cli)
set_target_properties(tandem-faultspec PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
