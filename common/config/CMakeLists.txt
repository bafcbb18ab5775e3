# Loading and validation of parameters and scenarios from YAML. Uses only tandem_control's
# headers (the parameter structs), never its objects, so it builds whatever state the control
# sources are in.
file(GLOB TANDEM_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tandem_config STATIC ${TANDEM_CONFIG_SOURCES})
target_include_directories(tandem_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Header-only use of tandem_control: its include directory and Eigen, not its archive, so that
# building tandem_config never waits on (or breaks with) the control sources.
target_include_directories(tandem_config PUBLIC
  $<TARGET_PROPERTY:tandem_control,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(tandem_config PUBLIC Eigen3::Eigen yaml-cpp)
# Lets tests and tools find config/default.yaml and scenarios/ in the source tree.
target_compile_definitions(tandem_config PUBLIC TANDEM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# config/scheduling.yaml is the built-in scheduling plan: embedded, so that a service does not
# depend on the working directory or an installed copy of the repository.
file(READ ${CMAKE_SOURCE_DIR}/config/scheduling.yaml TANDEM_SCHEDULING_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/config/scheduling.yaml)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_scheduling.hpp
  CONTENT "// Generated at configure time from config/scheduling.yaml. Do not edit.
#pragma once
namespace tandem::config {
inline constexpr const char* kBuiltinSchedulingYaml = R\"tandemyaml(@TANDEM_SCHEDULING_YAML@)tandemyaml\";
}  // namespace tandem::config
" @ONLY)
target_include_directories(tandem_config PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
