foreach(part sim bench monitor netdelay faultspec record)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()

# The runner: <build>/bin/tandem is a symlink to the source script, which imports its package
# (tools/tandem_cli) from beside its real path and runs the services found beside the link.
add_custom_target(tandem_runner ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/bin
  COMMAND ${CMAKE_COMMAND} -E create_symlink ${CMAKE_CURRENT_SOURCE_DIR}/tandem
          ${CMAKE_BINARY_DIR}/bin/tandem
  COMMENT "Linking bin/tandem to tools/tandem"
  VERBATIM)
