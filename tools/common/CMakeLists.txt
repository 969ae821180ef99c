add_library(dub4_host
  png_io.cpp
  kitti_import.cpp
  euroc_import.cpp
  odometry_error.cpp
  map_builder.cpp
  closure_error.cpp
)
target_include_directories(dub4_host PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_host PUBLIC dub4_hal dub4_core dub4_mapstore PNG::PNG PRIVATE dub4_warnings)
