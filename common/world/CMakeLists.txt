# The worlds the plant flies in (docs/worlds.md): the built-in model and DART. DART's headers
# and library stay inside this library (it links DART privately).
find_package(DART 6.12 CONFIG REQUIRED)
add_library(tandem_world STATIC src/builtin_world.cpp src/dart_world.cpp)
target_include_directories(tandem_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_world PUBLIC tandem_control PRIVATE dart)
