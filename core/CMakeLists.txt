# Pure algorithms: no files, SQLite, CAN or threads; caller-owned buffers only.
add_library(dub4_core
  image/illumination_invariant.cpp
  camera/stereo_calib.cpp
)
target_include_directories(dub4_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_core PUBLIC Eigen3::Eigen PRIVATE dub4_warnings)
