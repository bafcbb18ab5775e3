# Pure control library: Eigen only. No I/O, no clocks, no DDS, no logging.
file(GLOB TANDEM_CONTROL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tandem_control STATIC ${TANDEM_CONTROL_SOURCES})
target_include_directories(tandem_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_control PUBLIC Eigen3::Eigen)
