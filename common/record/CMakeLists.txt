# Recordings: the CDR encoder of the project's messages, the MCAP writer and the rosbag2-layout SQLite writer.
find_package(PkgConfig REQUIRED)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)   # MCAP chunks
find_package(ZLIB REQUIRED)                                 # MCAP's CRC-32
add_library(tandem_record STATIC src/recording.cpp src/mcap.cpp src/reader.cpp)
target_include_directories(tandem_record PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tandem_record PUBLIC tandem_msgs nlohmann_json::nlohmann_json Threads::Threads PkgConfig::SQLITE3 PkgConfig::ZSTD ZLIB::ZLIB)
