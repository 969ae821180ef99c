# Benchmarks print the figures recorded in docs/BENCHMARKS.md.
add_executable(bench_render bench_render.cpp)
target_link_libraries(bench_render PRIVATE dub4_sim dub4_warnings)
