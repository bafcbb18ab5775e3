# Vendor-neutral bus (libtandem_bus.so) and one plugin per vendor, loaded at run time.
find_package(OpenSSL REQUIRED)  # reads the DDS Security certificates to explain refusals
add_library(tandem_bus SHARED src/bus.cpp src/faults.cpp src/security.cpp)
target_include_directories(tandem_bus PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_bus PUBLIC ${CMAKE_DL_LIBS} Threads::Threads
                      PRIVATE OpenSSL::Crypto)

if(TANDEM_WITH_FASTDDS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fastdds/CMakeLists.txt)
  add_subdirectory(fastdds)
endif()
if(TANDEM_WITH_CYCLONEDDS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cyclonedds/CMakeLists.txt)
  add_subdirectory(cyclonedds)
endif()
