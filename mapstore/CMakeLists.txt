# SQLite experience graph (host), the compressed pod map bundle (writer and pod loader). Knows nothing of hal.
add_library(dub4_mapstore
  landmark_blob.cpp
  patch_blob.cpp
  map_db.cpp
  bundle_format.cpp
  bundle_writer.cpp
  map_bundle.cpp
  export_bundle.cpp
  closure_finder.cpp
  journal_merge.cpp
  vocabulary_file.cpp
  map_dump.cpp
  map_regions.cpp
)
target_include_directories(dub4_mapstore PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_mapstore PUBLIC dub4_core SQLite::SQLite3 PRIVATE dub4_warnings)
