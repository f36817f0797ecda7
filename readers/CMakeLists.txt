# lostplot_readers: log readers (ULog, DataFlash, ROS 1 bag, MCAP, ROS 2
# .db3 and bag folders, EuRoC/OpenVINS/VINS-Mono CSV, TUM). Decompression
# and sqlite3 are optional features: a missing library turns its feature into
# a Status::Unavailable at run time (scripts/packages.txt installs them all).
lostplot_add_library(readers
  SOURCES
    src/dataflash.cc
    src/decompress.cc
    src/format_detection.cc
    src/inspect_report.cc
    src/log_reader.cc
    src/mcap.cc
    src/ros1_bag.cc
    src/ros2_bag.cc
    src/ros_messages.cc
    src/text_logs.cc
    src/ulog.cc
    src/byte_source.cc
    src/velocity_selection.cc
    src/imu_selection.cc
  PUBLIC lostplot::detector
  PRIVATE yaml-cpp
)

option(LOSTPLOT_READERS_LZ4 "Read lz4-compressed bag and MCAP chunks" ON)
option(LOSTPLOT_READERS_ZSTD "Read zstd-compressed MCAP chunks" ON)
option(LOSTPLOT_READERS_BZ2 "Read bz2-compressed ROS 1 bag chunks" ON)
option(LOSTPLOT_READERS_SQLITE3 "Read ROS 2 .db3 bags" ON)

set(LOSTPLOT_READERS_FEATURES "")
if(LOSTPLOT_READERS_LZ4)
  pkg_check_modules(LZ4 IMPORTED_TARGET liblz4)
  if(LZ4_FOUND)
    target_link_libraries(lostplot_readers PRIVATE PkgConfig::LZ4)
    target_compile_definitions(lostplot_readers PRIVATE LOSTPLOT_HAVE_LZ4=1)
    list(APPEND LOSTPLOT_READERS_FEATURES lz4)
  endif()
endif()
if(LOSTPLOT_READERS_ZSTD)
  pkg_check_modules(ZSTD IMPORTED_TARGET libzstd)
  if(ZSTD_FOUND)
    target_link_libraries(lostplot_readers PRIVATE PkgConfig::ZSTD)
    target_compile_definitions(lostplot_readers PRIVATE LOSTPLOT_HAVE_ZSTD=1)
    list(APPEND LOSTPLOT_READERS_FEATURES zstd)
  endif()
endif()
if(LOSTPLOT_READERS_BZ2)
  find_package(BZip2)
  if(BZIP2_FOUND)
    target_link_libraries(lostplot_readers PRIVATE BZip2::BZip2)
    target_compile_definitions(lostplot_readers PRIVATE LOSTPLOT_HAVE_BZ2=1)
    list(APPEND LOSTPLOT_READERS_FEATURES bz2)
  endif()
endif()
if(LOSTPLOT_READERS_SQLITE3)
  find_package(SQLite3)
  if(SQLite3_FOUND)
    target_link_libraries(lostplot_readers PRIVATE SQLite::SQLite3)
    target_compile_definitions(lostplot_readers PRIVATE LOSTPLOT_HAVE_SQLITE3=1)
    list(APPEND LOSTPLOT_READERS_FEATURES sqlite3)
  endif()
endif()
find_package(ZLIB)
if(ZLIB_FOUND)
  # CRC-32 checks of MCAP chunks.
  target_link_libraries(lostplot_readers PRIVATE ZLIB::ZLIB)
  target_compile_definitions(lostplot_readers PRIVATE LOSTPLOT_HAVE_ZLIB=1)
  list(APPEND LOSTPLOT_READERS_FEATURES zlib)
endif()
message(STATUS "lostplot readers: optional features built: ${LOSTPLOT_READERS_FEATURES}")
