# The IDL text goes into the recording, so that a reader decodes it with the definitions it was
# encoded with.
set(idl_text_header ${CMAKE_CURRENT_BINARY_DIR}/include/tandem/msg/idl_text.hpp)
add_custom_command(
  OUTPUT ${idl_text_header}
  COMMAND ${Python3_EXECUTABLE} ${TANDEM_IDLGEN_DIR}/emit_idl_text.py --out ${idl_text_header} ${TANDEM_IDL_FILES}
  DEPENDS ${TANDEM_IDL_FILES} ${TANDEM_IDLGEN_DIR}/emit_idl_text.py
  COMMENT "Generating tandem/msg/idl_text.hpp from the IDL")
add_executable(tandem-recorder main.cpp ${idl_text_header})
target_include_directories(tandem-recorder PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(tandem-recorder PRIVATE tandem_runtime tandem_record)
