# Pure control library: Eigen, and the IDL's enums (tandem/msg/enums.hpp: mission phases and
# modes are the contract's). No I/O, no clocks, no DDS, no logging.
file(GLOB TANDEM_CONTROL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tandem_control STATIC ${TANDEM_CONTROL_SOURCES})
target_include_directories(tandem_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_control PUBLIC Eigen3::Eigen tandem_msgs)
