# The IDL is the single source of truth. This directory generates the project's own message
# structs (target tandem_msgs); the vendor backends under common/bus/ run their vendors'
# generators (fastddsgen, idlc) on the same files.
file(GLOB TANDEM_IDL_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tandem/*.idl)
set(TANDEM_IDL_FILES ${TANDEM_IDL_FILES} CACHE INTERNAL "Tandem IDL files")
set(TANDEM_IDLGEN_DIR ${CMAKE_SOURCE_DIR}/tools/idlgen CACHE INTERNAL "IDL generator scripts")
file(GLOB TANDEM_IDLGEN_SCRIPTS CONFIGURE_DEPENDS ${TANDEM_IDLGEN_DIR}/*.py)
set(TANDEM_IDLGEN_SCRIPTS ${TANDEM_IDLGEN_SCRIPTS} CACHE INTERNAL "")

set(msg_header ${CMAKE_CURRENT_BINARY_DIR}/include/tandem/msg/messages.hpp)
set(enums_header ${CMAKE_CURRENT_BINARY_DIR}/include/tandem/msg/enums.hpp)
add_custom_command(
  OUTPUT ${msg_header} ${enums_header}
  COMMAND ${Python3_EXECUTABLE} ${TANDEM_IDLGEN_DIR}/emit_app.py --out ${msg_header} --enums-out ${enums_header} ${TANDEM_IDL_FILES}
  DEPENDS ${TANDEM_IDL_FILES} ${TANDEM_IDLGEN_SCRIPTS}
  COMMENT "Generating tandem/msg/messages.hpp from the IDL")
# The IDL text itself, for what carries it on: a recording's schemas and metadata, so that a
# reader decodes a sample with the definitions it was encoded with.
set(idl_text_header ${CMAKE_CURRENT_BINARY_DIR}/include/tandem/msg/idl_text.hpp)
add_custom_command(
  OUTPUT ${idl_text_header}
  COMMAND ${Python3_EXECUTABLE} ${TANDEM_IDLGEN_DIR}/emit_idl_text.py --out ${idl_text_header} ${TANDEM_IDL_FILES}
  DEPENDS ${TANDEM_IDL_FILES} ${TANDEM_IDLGEN_DIR}/emit_idl_text.py
  COMMENT "Generating tandem/msg/idl_text.hpp from the IDL")
add_custom_target(tandem_msgs_gen DEPENDS ${msg_header} ${enums_header} ${idl_text_header})
add_library(tandem_msgs INTERFACE)
add_dependencies(tandem_msgs tandem_msgs_gen)
target_include_directories(tandem_msgs INTERFACE ${CMAKE_CURRENT_BINARY_DIR}/include)
