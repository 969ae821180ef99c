add_subdirectory(can)
add_subdirectory(runtime)
add_subdirectory(config)
add_subdirectory(journal)
add_subdirectory(pipeline)
add_subdirectory(pod)
# The dub4 command: the pod runtime (run), the demo, and the constrained-hardware bench.
add_executable(dub4 main.cpp demo_command.cpp bench_command.cpp)
# The demo reports its steps with the host tools' progress reporter (standard library only; never on
# the frame path).
target_link_libraries(dub4 PRIVATE dub4_pod dub4_cli dub4_progress dub4_hal dub4_core dub4_warnings)
