cmake_minimum_required(VERSION 3.25)
# RelWithDebInfo with line tables (-g1): a backtrace keeps every function, file and line, and
# the build takes about a quarter less than with full debug info (-g). For local variables in
# gdb: -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g -DNDEBUG" (a cache entry given first wins).
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG" CACHE STRING "C++ flags of the RelWithDebInfo build")
set(CMAKE_C_FLAGS_RELWITHDEBINFO "-O2 -g1 -DNDEBUG" CACHE STRING "C flags of the RelWithDebInfo build")
project(tandem C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_C_STANDARD 11)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(TANDEM_WITH_FASTDDS "Build the Fast DDS bus backend" ON)
option(TANDEM_WITH_CYCLONEDDS "Build the Cyclone DDS bus backend" ON)
option(TANDEM_BUILD_TESTS "Build the tests" ON)

# Every executable in <build>/bin, every library (and bus plugin) in <build>/lib.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_BUILD_RPATH "$ORIGIN/../lib")

add_compile_options(
  "$<$<COMPILE_LANGUAGE:CXX>:-Wall;-Wextra>"
  "$<$<COMPILE_LANGUAGE:C>:-Wall>")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
# Debian's interpreter: it is the one with python3-yaml, numpy and matplotlib from apt.
if(EXISTS /usr/bin/python3 AND NOT Python3_EXECUTABLE)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter")
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_package(Threads REQUIRED)

set(TANDEM_SOURCE_DIR ${CMAKE_SOURCE_DIR})

if(TANDEM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(services)
add_subdirectory(tools)
if(TANDEM_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# Everything a run needs (the README's run command builds only this, not the tests).
add_custom_target(tandem_system)
add_dependencies(tandem_system tandem-sim tandem_runner tandem-force-bridge tandem-admittance
                 tandem-position-ctrl tandem-attitude-ctrl tandem-allocator tandem-actuator-agent
                 tandem-plant tandem-monitor tandem-recorder)
foreach(plugin tandem_bus_fastdds tandem_bus_cyclonedds)
  if(TARGET ${plugin})
    add_dependencies(tandem_system ${plugin})
  endif()
endforeach()
