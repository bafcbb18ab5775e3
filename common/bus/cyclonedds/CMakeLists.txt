# The Cyclone DDS backend plugin: libtandem_bus_cyclonedds.so, dlopened by libtandem_bus.so.
find_package(CycloneDDS REQUIRED)

# idlc's C types for every IDL file. They stay in this directory's build dir: fastddsgen emits
# headers with the same names (common.h, plant.h ...) for the Fast DDS backend.
# DEFAULT_EXTENSIBILITY final: anything else makes Cyclone use XCDR2, which Fast DDS 2.9
# cannot read.
idlc_generate(TARGET tandem_cyclone_types FILES ${TANDEM_IDL_FILES} DEFAULT_EXTENSIBILITY final)

# Conversions tandem::msg::X <-> tandem_X and the type table, generated from the same IDL.
set(conv_cpp ${CMAKE_CURRENT_BINARY_DIR}/cyclone_types.cpp)
add_custom_command(
  OUTPUT ${conv_cpp}
  COMMAND ${Python3_EXECUTABLE} ${TANDEM_IDLGEN_DIR}/emit_cyclonedds.py --out ${conv_cpp} ${TANDEM_IDL_FILES}
  DEPENDS ${TANDEM_IDL_FILES} ${TANDEM_IDLGEN_DIR}/emit_cyclonedds.py ${TANDEM_IDLGEN_DIR}/idlparse.py
  COMMENT "Generating the Cyclone DDS conversions from the IDL")

# The built-in profiles are the files in deploy/cyclone/, embedded so that the plugin does not
# depend on the working directory or on an installed copy of the repository.
set(profile_dir ${TANDEM_SOURCE_DIR}/deploy/cyclone)
file(READ ${profile_dir}/localhost.xml TANDEM_CYCLONE_LOCALHOST_XML)
file(READ ${profile_dir}/lan.xml TANDEM_CYCLONE_LAN_XML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${profile_dir}/localhost.xml ${profile_dir}/lan.xml)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_profiles.hpp
  CONTENT "// Generated at configure time from deploy/cyclone/*.xml. Do not edit.
#pragma once
namespace tandem::bus::cyclonedds {
inline constexpr const char* kLocalhostProfileXml = R\"tandemxml(@TANDEM_CYCLONE_LOCALHOST_XML@)tandemxml\";
inline constexpr const char* kLanProfileTemplateXml = R\"tandemxml(@TANDEM_CYCLONE_LAN_XML@)tandemxml\";
}  // namespace tandem::bus::cyclonedds
" @ONLY)

file(GLOB backend_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tandem_bus_cyclonedds MODULE ${backend_sources} ${conv_cpp})
set_target_properties(tandem_bus_cyclonedds PROPERTIES
  PREFIX "lib" OUTPUT_NAME tandem_bus_cyclonedds
  CXX_VISIBILITY_PRESET hidden C_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(tandem_bus_cyclonedds PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_BINARY_DIR})
# Only the interface headers of tandem_bus: the plugin is loaded by libtandem_bus.so and must not
# pull a second copy of it in.
target_include_directories(tandem_bus_cyclonedds PRIVATE
  $<TARGET_PROPERTY:tandem_bus,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(tandem_bus_cyclonedds PRIVATE tandem_cyclone_types tandem_msgs CycloneDDS::ddsc)
# Loading a Tandem participant loads the plugin: build it with the bus.
add_dependencies(tandem_bus tandem_bus_cyclonedds)

# The raw-vendor baseline of the benchmarks (tandem bench).
add_subdirectory(bench)
