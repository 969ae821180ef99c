# Hardware abstraction: camera sources (stereo logs), later CAN bus and clock. Knows nothing of mapstore.
add_library(dub4_hal
  camera/rectifying_source.cpp
  log/calib_io.cpp
  log/text_io.cpp
  log/pnm_io.cpp
  log/compressed_frame.cpp
  log/stereo_log_reader.cpp
  log/stereo_log_writer.cpp
)
target_include_directories(dub4_hal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_hal PUBLIC dub4_core opencv_core_only PRIVATE dub4_warnings)

add_subdirectory(can)
