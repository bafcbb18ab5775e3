# tandem-record-derive: a recording's flight record by the plant's own code (docs/recording.md).
add_executable(tandem-record-derive derive.cpp)
target_link_libraries(tandem-record-derive PRIVATE tandem_chain tandem_config tandem_record tandem_outputs tandem_cli)
