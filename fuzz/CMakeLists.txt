# The fuzz targets' bodies (fuzz_targets.h): built in every build, so the normal suite replays the seed
# corpora and the crash files through them (tests/fuzz/test_fuzz_replay.cpp); the libFuzzer programs
# fuzz_<name> only with DUB4_FUZZ=ON (clang). fuzz/README.md: how to run them.
add_library(dub4_fuzz_targets fuzz_targets.cpp)
target_include_directories(dub4_fuzz_targets PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_fuzz_targets PUBLIC dub4_hal dub4_can dub4_mapstore dub4_pod_config PRIVATE dub4_warnings)

# Writes the seed corpora (fuzz/corpus/<name>/) with the project's own writers: fuzz/make_seeds.sh.
add_executable(dub4_fuzz_make_seeds make_seeds.cpp)
target_link_libraries(dub4_fuzz_make_seeds PRIVATE dub4_fuzz_targets dub4_journal dub4_hal dub4_can dub4_mapstore dub4_warnings)

if(DUB4_FUZZ)
  foreach(name calib_yml meta_yml pod_yml pnm times_groundtruth candump landmark_blob bundle map_db journal_merge)
    add_executable(fuzz_${name} fuzz_main.cpp)
    target_compile_definitions(fuzz_${name} PRIVATE DUB4_FUZZ_TARGET="${name}")
    target_link_libraries(fuzz_${name} PRIVATE dub4_fuzz_targets dub4_warnings)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
