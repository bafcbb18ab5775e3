add_executable(tandem-recorder main.cpp)
target_link_libraries(tandem-recorder PRIVATE tandem_runtime tandem_record tandem_config tandem_scene)
