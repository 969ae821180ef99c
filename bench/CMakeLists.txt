# Benchmarks print the figures recorded in docs/BENCHMARKS.md.
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE dub4_sim dub4_warnings)

add_executable(bench_pose bench_pose.cpp)
target_link_libraries(bench_pose PRIVATE dub4_core dub4_warnings)

add_executable(bench_features bench_features.cpp)
target_link_libraries(bench_features PRIVATE dub4_core dub4_warnings)
