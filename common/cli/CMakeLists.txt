# The command line of every Tandem program: CLI11 with one convention for usage errors.
add_library(tandem_cli INTERFACE)
target_include_directories(tandem_cli INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_cli INTERFACE CLI11::CLI11)
