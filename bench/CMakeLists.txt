# Benchmarks print the figures recorded in docs/BENCHMARKS.md.
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE dub4_sim dub4_warnings)

add_executable(bench_pose bench_pose.cpp)
target_link_libraries(bench_pose PRIVATE dub4_core dub4_warnings)

add_executable(bench_features bench_features.cpp)
target_link_libraries(bench_features PRIVATE dub4_core dub4_warnings)

# Optional peer benchmark (bench/peers/): our front end and pose solver against OpenCV
# features2d/calib3d and Ceres. The peers are used by this target only, never by the product.
option(DUB4_PEER_BENCH "Build benchmarks against OpenCV features2d/calib3d and Ceres" OFF)
if(DUB4_PEER_BENCH)
  # Debian's OpenCV packages ship no CMake package config: find the modules by hand.
  find_path(DUB4_PEER_OPENCV_INCLUDE_DIR opencv2/features2d.hpp PATH_SUFFIXES opencv4)
  set(DUB4_PEER_MISSING "")
  if(NOT DUB4_PEER_OPENCV_INCLUDE_DIR)
    list(APPEND DUB4_PEER_MISSING "OpenCV headers (opencv2/features2d.hpp, opencv2/calib3d.hpp)")
  endif()
  set(DUB4_PEER_OPENCV_LIBRARIES "")
  foreach(module core imgproc flann features2d calib3d)
    find_library(DUB4_PEER_OPENCV_${module}_LIBRARY opencv_${module})
    if(DUB4_PEER_OPENCV_${module}_LIBRARY)
      list(APPEND DUB4_PEER_OPENCV_LIBRARIES ${DUB4_PEER_OPENCV_${module}_LIBRARY})
    else()
      list(APPEND DUB4_PEER_MISSING "libopencv_${module}")
    endif()
  endforeach()
  find_package(Ceres QUIET)
  if(NOT Ceres_FOUND)
    list(APPEND DUB4_PEER_MISSING "Ceres (CMake package config)")
  endif()

  if(DUB4_PEER_MISSING STREQUAL "")
    add_executable(bench_peers peers/bench_peers.cpp)
    # SYSTEM: OpenCV's headers warn under C++20 and our -Werror applies to our code only. Ceres is an
    # imported target, so its include directories are SYSTEM already.
    target_include_directories(bench_peers SYSTEM PRIVATE ${DUB4_PEER_OPENCV_INCLUDE_DIR})
    target_link_libraries(bench_peers PRIVATE dub4_core dub4_warnings ${DUB4_PEER_OPENCV_LIBRARIES} Ceres::ceres)
    target_compile_definitions(bench_peers PRIVATE DUB4_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  else()
    string(REPLACE ";" ", " DUB4_PEER_MISSING_TEXT "${DUB4_PEER_MISSING}")
    message(WARNING "DUB4_PEER_BENCH is ON but these peers were not found: ${DUB4_PEER_MISSING_TEXT}. "
                    "bench_peers is skipped (Debian: apt-get install libopencv-features2d-dev "
                    "libopencv-calib3d-dev libceres-dev).")
  endif()
endif()

add_executable(bench_graph bench_graph.cpp)
target_link_libraries(bench_graph PRIVATE dub4_core dub4_warnings)

add_executable(bench_ranking bench_ranking.cpp)
target_link_libraries(bench_ranking PRIVATE dub4_core dub4_warnings)

add_executable(bench_bundle bench_bundle.cpp)
target_link_libraries(bench_bundle PRIVATE dub4_mapstore dub4_warnings)

# The virtual clock's cost model against this machine's timings (docs/BENCHMARKS.md, "cost model").
add_executable(bench_frame_costs bench_frame_costs.cpp)
target_link_libraries(bench_frame_costs PRIVATE dub4_pod dub4_pipeline dub4_hal dub4_core dub4_warnings)

# Loop closures along new experiences merged from pod journals (issue #10 figures).
add_executable(bench_merge_closures bench_merge_closures.cpp)
target_link_libraries(bench_merge_closures PRIVATE dub4_pod dub4_host dub4_sim dub4_mapstore dub4_warnings)

# Compressed stereo logs: bytes per km per condition and decode time per stereo frame (issue #10).
add_executable(bench_log_codec bench_log_codec.cpp)
target_link_libraries(bench_log_codec PRIVATE dub4_sim dub4_hal dub4_core dub4_warnings)

# SURF-style blobs (issue 11): speed on a log's frames and Graffiti repeatability. bench_surf_sift, a
# peer bench (DUB4_PEER_BENCH), adds OpenCV SIFT from features2d; it needs no Ceres.
add_executable(bench_surf bench_surf.cpp)
target_link_libraries(bench_surf PRIVATE dub4_core dub4_hal dub4_host dub4_warnings)
if(DUB4_PEER_BENCH)
  if(DUB4_PEER_OPENCV_INCLUDE_DIR AND DUB4_PEER_OPENCV_features2d_LIBRARY AND DUB4_PEER_OPENCV_imgproc_LIBRARY
     AND DUB4_PEER_OPENCV_flann_LIBRARY)
    add_executable(bench_surf_sift bench_surf.cpp)
    target_include_directories(bench_surf_sift SYSTEM PRIVATE ${DUB4_PEER_OPENCV_INCLUDE_DIR})
    target_compile_definitions(bench_surf_sift PRIVATE DUB4_BENCH_SURF_SIFT=1)
    target_link_libraries(bench_surf_sift PRIVATE dub4_core dub4_hal dub4_host dub4_warnings
                          ${DUB4_PEER_OPENCV_features2d_LIBRARY} ${DUB4_PEER_OPENCV_flann_LIBRARY}
                          ${DUB4_PEER_OPENCV_imgproc_LIBRARY})
  else()
    message(WARNING "DUB4_PEER_BENCH is ON but OpenCV features2d was not found: bench_surf_sift is skipped "
                    "(Debian: apt-get install libopencv-features2d-dev).")
  endif()
endif()

# ACF channels and patch detection per candidate node (issue 12).
add_executable(bench_patch bench_patch.cpp)
target_link_libraries(bench_patch PRIVATE dub4_core dub4_hal dub4_host dub4_warnings)

# FAB-MAP (issue 13): query time on 10 000 places, Chow-Liu, vocabulary training, quantisation.
add_executable(bench_place bench_place.cpp)
target_link_libraries(bench_place PRIVATE dub4_core dub4_warnings)

# The pod's init-time memory budget for a pod.yml, term by term (issue 16's size and budget report).
add_executable(bench_memory_budget bench_memory_budget.cpp)
target_link_libraries(bench_memory_budget PRIVATE dub4_pod_config dub4_warnings)
target_compile_definitions(bench_memory_budget PRIVATE DUB4_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# bench/soak.sh's allocation counter, LD_PRELOADed into the pod (bench/alloc_probe.c).
add_library(dub4_alloc_probe SHARED alloc_probe.c)
set_target_properties(dub4_alloc_probe PROPERTIES OUTPUT_NAME dub4_alloc_probe)
