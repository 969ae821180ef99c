# The synthetic town: a seeded procedural street world, a physically based stereo renderer and the
# log writer that turns a traverse into a stereo log. Host-only (threads and files allowed).
add_library(dub4_sim
  route.cpp
  road_network.cpp
  drive_path.cpp
  traffic.cpp
  mesh_builder.cpp
  textures.cpp
  materials.cpp
  world_builder.cpp
  conditions.cpp
  traverse.cpp
  rasterizer.cpp
  shadow_map.cpp
  renderer.cpp
  camera_response.cpp
  render_log.cpp
  contact_sheet.cpp
)
target_include_directories(dub4_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_sim PUBLIC dub4_core dub4_hal dub4_host Eigen3::Eigen Threads::Threads PRIVATE dub4_warnings)
# Host-only renderer: fast-math is safe here (no NaN logic; same binary gives the same bytes) and
# buys ~40 % speed. Never used for core or the pod.
target_compile_options(dub4_sim PRIVATE -O3 -ffast-math)
