include(GoogleTest)
# One test binary per area; DUB4_SOURCE_DIR and DUB4_TEST_DATA_DIR (tests/data, inside the repository)
# tell tests where fixtures are. No test reads outside the repository.
function(dub4_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main dub4_warnings)
  target_compile_definitions(${name} PRIVATE
    DUB4_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DUB4_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  # Each test is labelled with its binary, so that `ctest -L` runs whole suites (the QEMU subset of
  # scripts/cross-aarch64.sh).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS ${name})
endfunction()

# The program a test starts for TARGET, as DUB4_..._TOOL. In a cross build
# (cmake/toolchain-aarch64-linux-gnu.cmake) the tools are aarch64 programs the build machine cannot
# exec, and ctest runs only the test itself under CMAKE_CROSSCOMPILING_EMULATOR: the test then gets
# a shell script that execs the tool under the same emulator (exec, so a signal sent to it reaches
# the tool).
function(dub4_tool_path out target)
  if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
    list(JOIN CMAKE_CROSSCOMPILING_EMULATOR "' '" emulator)
    set(wrapper ${CMAKE_CURRENT_BINARY_DIR}/emulated/${target})
    file(GENERATE OUTPUT ${wrapper}
      CONTENT "#!/bin/sh\nexec '${emulator}' '$<TARGET_FILE:${target}>' \"$@\"\n"
      FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
    set(${out} ${wrapper} PARENT_SCOPE)
  else()
    set(${out} $<TARGET_FILE:${target}> PARENT_SCOPE)
  endif()
endfunction()
foreach(tool dub4-sim dub4-import dub4-vo dub4-map dub4-eval dub4-place dub4)
  string(TOUPPER ${tool} var)
  string(REPLACE "-" "_" var ${var})
  dub4_tool_path(${var}_PATH ${tool})  # DUB4_SIM_PATH, ..., DUB4_PATH (the pod)
endforeach()

dub4_test(test_core core/test_illumination_invariant.cpp core/test_stereo_calib.cpp core/test_lossless_codec.cpp
          core/test_yaml_text.cpp)
target_link_libraries(test_core PRIVATE dub4_core)

dub4_test(test_hal hal/test_stereo_log.cpp hal/test_log_writer.cpp hal/test_kitti_import.cpp hal/test_compressed_log.cpp)
target_link_libraries(test_hal PRIVATE dub4_hal dub4_host)

dub4_test(test_sim sim/test_sim_determinism.cpp sim/test_sim_projection.cpp sim/test_sim_conditions.cpp sim/test_sim_shadow_invariance.cpp
          sim/test_sim_network.cpp)
target_link_libraries(test_sim PRIVATE dub4_sim dub4_host)

dub4_test(test_vo vo/test_vo.cpp)
target_link_libraries(test_vo PRIVATE dub4_core dub4_sim)

dub4_test(test_rectify hal/test_rectification.cpp hal/test_euroc_import.cpp)
target_link_libraries(test_rectify PRIVATE dub4_hal dub4_host)

dub4_test(test_geometry geometry/test_euler.cpp geometry/test_p3p.cpp geometry/test_pose_solver.cpp
  geometry/test_ransac_pose.cpp geometry/test_no_allocation.cpp)
target_link_libraries(test_geometry PRIVATE dub4_core)

dub4_test(test_features features/test_image_ops.cpp features/test_fast.cpp features/test_bucketing.cpp
          features/test_brief.cpp features/test_no_alloc.cpp)
target_link_libraries(test_features PRIVATE dub4_core)

# SURF-style blobs; its own binary because it counts allocations (tests/vo/alloc_counter.h replaces
# operator new and malloc, which test_features' no-allocation test does its own way).
dub4_test(test_surf features/test_surf.cpp)
target_link_libraries(test_surf PRIVATE dub4_core)

# ACF channels, the linear SVM and the int8 patch detectors (its own binary: alloc_counter.h).
dub4_test(test_patch patch/test_patch.cpp)
target_link_libraries(test_patch PRIVATE dub4_core)

# FAB-MAP: vocabulary, Chow-Liu tree, inverted-index query (its own binary: alloc_counter.h).
dub4_test(test_place place/test_place.cpp)
target_link_libraries(test_place PRIVATE dub4_core)

dub4_test(test_vo_parts vo/test_stereo_and_alignment.cpp vo/test_vo_kitti.cpp)
target_link_libraries(test_vo_parts PRIVATE dub4_core dub4_hal dub4_host)

dub4_test(test_graph graph/test_graph_search.cpp)
target_link_libraries(test_graph PRIVATE dub4_core)
target_include_directories(test_graph PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)

dub4_test(test_mapstore mapstore/test_map_db.cpp mapstore/test_map_bundle.cpp mapstore/test_vocabulary_file.cpp
          mapstore/test_map_db_hardening.cpp)
target_link_libraries(test_mapstore PRIVATE dub4_mapstore SQLite::SQLite3)
target_include_directories(test_mapstore PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo ${CMAKE_CURRENT_SOURCE_DIR}/graph)

dub4_test(test_map_tool mapstore/test_map_tool.cpp)
target_link_libraries(test_map_tool PRIVATE dub4_mapstore dub4_sim)
target_compile_definitions(test_map_tool PRIVATE DUB4_MAP_TOOL="${DUB4_MAP_PATH}")
add_dependencies(test_map_tool dub4-map)

dub4_test(test_worker_pool runtime/test_worker_pool.cpp)
target_link_libraries(test_worker_pool PRIVATE dub4_runtime)

dub4_test(test_path_memory localise/test_path_memory.cpp localise/test_ranking_recent_attempts.cpp
          localise/test_ranking.cpp localise/test_ranking_no_alloc.cpp)
target_link_libraries(test_path_memory PRIVATE dub4_core)
target_include_directories(test_path_memory PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)

dub4_test(test_can can/test_crc_e2e.cpp can/test_message_codec.cpp can/test_pose_frames.cpp can/test_candump.cpp
          can/test_memory_bus.cpp can/test_socketcan.cpp can/test_can_factory.cpp can/test_can_no_alloc.cpp
          can/test_dbc_candied.cpp can/test_candump_log2asc.cpp)
target_link_libraries(test_can PRIVATE dub4_can dub4_can_messages)
target_include_directories(test_can PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)

dub4_test(test_node_matcher localise/test_node_matcher.cpp)
target_link_libraries(test_node_matcher PRIVATE dub4_core)
target_include_directories(test_node_matcher PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)
# The point cues on a few rendered frames (its own binary: alloc_counter.h replaces malloc).
dub4_test(test_point_cues localise/test_point_cues.cpp)
target_link_libraries(test_point_cues PRIVATE dub4_host dub4_sim dub4_core)
target_include_directories(test_point_cues PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)

# Patch mining and the patch cue on rendered frames (its own binary: alloc_counter.h replaces malloc).
dub4_test(test_patch_mining localise/test_patch_mining.cpp)
target_link_libraries(test_patch_mining PRIVATE dub4_host dub4_sim dub4_core)
target_include_directories(test_patch_mining PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)

dub4_test(test_eval_report eval/test_eval_report.cpp eval/test_report_json.cpp eval/test_report_html.cpp
          eval/test_report_chromium.cpp)
# libpng reads back Chromium's screenshot of the report.
target_link_libraries(test_eval_report PRIVATE dub4_eval_report PNG::PNG)

# The global accuracy measure (thesis §7.4.3) on a small map in a real MapDb.
dub4_test(test_global_accuracy eval/test_global_accuracy.cpp)
target_link_libraries(test_global_accuracy PRIVATE dub4_eval_accuracy dub4_mapstore dub4_core)

dub4_test(test_localiser localise/test_localiser.cpp localise/test_experience_policy.cpp)
target_link_libraries(test_localiser PRIVATE dub4_runtime dub4_core)
target_include_directories(test_localiser PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo ${CMAKE_CURRENT_SOURCE_DIR}/graph)
dub4_test(test_place_recognition localise/test_place_recognition.cpp)
target_link_libraries(test_place_recognition PRIVATE dub4_runtime dub4_core)
target_include_directories(test_place_recognition PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo ${CMAKE_CURRENT_SOURCE_DIR}/graph)

dub4_test(test_pod pod/test_pod_runtime.cpp pod/test_pod_can_decode.cpp pod/test_pod_bad_frames.cpp
          pod/test_pod_map_faults.cpp)
target_link_libraries(test_pod PRIVATE dub4_pod dub4_host dub4_sim dub4_mapstore)
target_include_directories(test_pod PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)
# The pod with its journal on, every thread's allocations counted: its own binary, as alloc_counter.h
# replaces the process's allocator (and test_pod has its own no-heap test).
dub4_test(test_pod_journal pod/test_pod_journal_no_alloc.cpp)
target_link_libraries(test_pod_journal PRIVATE dub4_pod dub4_host dub4_sim dub4_mapstore)
target_include_directories(test_pod_journal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)

# The pod journal and dub4-map merge (the CLI test runs the dub4-map binary).
dub4_test(test_journal journal/test_journal.cpp journal/test_journal_merge_refusals.cpp
          journal/test_journal_disk_full.cpp journal/test_journal_capacity.cpp journal/test_journal_no_alloc.cpp
          journal/test_merge_cli.cpp)
target_link_libraries(test_journal PRIVATE dub4_journal dub4_mapstore SQLite::SQLite3)
target_include_directories(test_journal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/vo)
target_compile_definitions(test_journal PRIVATE DUB4_MAP_TOOL="${DUB4_MAP_PATH}")
add_dependencies(test_journal dub4-map)

dub4_test(test_pod_config config/test_pod_config.cpp config/test_pod_config_errors.cpp
          config/test_pod_config_validate.cpp config/test_memory_budget.cpp)
# The journal library only so the memory budget can be checked against PodJournal's real allocations.
target_link_libraries(test_pod_config PRIVATE dub4_pod_config dub4_journal)

dub4_test(test_eval_tool eval/test_eval_tool.cpp)
target_link_libraries(test_eval_tool PRIVATE dub4_host dub4_sim dub4_mapstore)
target_include_directories(test_eval_tool PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/pod)
target_compile_definitions(test_eval_tool PRIVATE DUB4_EVAL_TOOL="${DUB4_EVAL_PATH}")
add_dependencies(test_eval_tool dub4-eval)

# The flag tables (firmware/config/cli_flags.h), and every program's --help against its parser and README.
dub4_test(test_cli tools/test_cli_flags.cpp tools/test_tool_help.cpp)
target_link_libraries(test_cli PRIVATE dub4_cli)
target_compile_definitions(test_cli PRIVATE
  DUB4_SIM_TOOL="${DUB4_SIM_PATH}" DUB4_IMPORT_TOOL="${DUB4_IMPORT_PATH}"
  DUB4_VO_TOOL="${DUB4_VO_PATH}" DUB4_MAP_TOOL="${DUB4_MAP_PATH}"
  DUB4_EVAL_TOOL="${DUB4_EVAL_PATH}" DUB4_POD_TOOL="${DUB4_PATH}"
  DUB4_PLACE_TOOL="${DUB4_PLACE_PATH}")
add_dependencies(test_cli dub4-sim dub4-import dub4-vo dub4-map dub4-eval dub4 dub4-place)

# Issue 14, the pod's refusals end to end: `dub4 run` with a configuration or calibration it refuses
# exits with the reason and sends its FAULT heartbeat on the candump backend meanwhile; dub4-vo and
# dub4-map build refuse the YAML that hung them.
dub4_test(test_hardening hardening/test_refused_config.cpp)
target_link_libraries(test_hardening PRIVATE dub4_can dub4_can_messages dub4_hal)
target_compile_definitions(test_hardening PRIVATE DUB4_POD_TOOL="${DUB4_PATH}" DUB4_VO_TOOL="${DUB4_VO_PATH}"
                           DUB4_MAP_TOOL="${DUB4_MAP_PATH}")
add_dependencies(test_hardening dub4 dub4-vo dub4-map)

# The progress reporter of the host tools (tools/common/progress.h).
dub4_test(test_progress tools/test_progress.cpp)
target_link_libraries(test_progress PRIVATE dub4_progress)

# dub4-place: precision-recall on hand-made scores, JPEG and image-folder/log inputs.
dub4_test(test_place_eval place_eval/test_precision_recall.cpp place_eval/test_place_images.cpp)
target_link_libraries(test_place_eval PRIVATE dub4_place_eval dub4_host)
# dub4-place end to end (the binary) on a synthetic folder pair, with the vocabulary the repository ships.
dub4_test(test_place_tool place_eval/test_place_tool.cpp)
target_link_libraries(test_place_tool PRIVATE dub4_host)
target_compile_definitions(test_place_tool PRIVATE DUB4_PLACE_TOOL="${DUB4_PLACE_PATH}")
add_dependencies(test_place_tool dub4-place)

# The universal intrinsics' target (NEON on aarch64, SSE2+ on x86-64) and scalar references of the
# vectorised kernels that had none elsewhere (issue 16; docs/ECU.md).
dub4_test(test_simd simd/test_simd.cpp)
target_link_libraries(test_simd PRIVATE dub4_core)

# The fuzz targets' seed corpora and crash files replayed through their bodies (fuzz/README.md).
dub4_test(test_fuzz_replay fuzz/test_fuzz_replay.cpp)
target_link_libraries(test_fuzz_replay PRIVATE dub4_fuzz_targets)

# The fleet pipeline on a real, single-node Slurm (issue 15, docs/FLEET.md): tools/fleet/submit.sh
# against `dub4-map build`, with one array task killed half-way. Skipped (77) where Slurm cannot start.
if(NOT CMAKE_CROSSCOMPILING)
  add_test(NAME fleet_slurm
    COMMAND ${PROJECT_SOURCE_DIR}/tests/fleet/test_fleet_slurm.sh $<TARGET_FILE_DIR:dub4-map> ${PROJECT_SOURCE_DIR})
  set_tests_properties(fleet_slurm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 2400 LABELS fleet_slurm)
endif()

# The map's regions and one region's bundle (issue 15: dub4-map regions, export --region).
dub4_test(test_map_regions mapstore/test_map_regions.cpp)
target_link_libraries(test_map_regions PRIVATE dub4_mapstore)
