add_library(dub4_host
  png_io.cpp
  jpeg_io.cpp
  kitti_import.cpp
  euroc_import.cpp
  odometry_error.cpp
  map_builder.cpp
  patch_stage.cpp
  closure_error.cpp
  build_with_progress.cpp
  cue_list.cpp
  vocab_stage.cpp
  fleet_stages.cpp
)
target_include_directories(dub4_host PUBLIC ${PROJECT_SOURCE_DIR})
# The place-recognition vocabulary the repository ships (docs/PLACE_RECOGNITION.md): host tools' default.
set_source_files_properties(vocab_stage.cpp PROPERTIES COMPILE_DEFINITIONS
  DUB4_SHIPPED_VOCABULARY="${PROJECT_SOURCE_DIR}/mapstore/data/town-w9.d4voc")
target_link_libraries(dub4_host PUBLIC dub4_hal dub4_core dub4_mapstore dub4_progress dub4_cli PNG::PNG JPEG::JPEG PRIVATE dub4_warnings)

# The progress reporter of every long host step (tools/common/progress.h). Standard library only.
add_library(dub4_progress progress.cpp)
target_include_directories(dub4_progress PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_progress PUBLIC Threads::Threads PRIVATE dub4_warnings)
