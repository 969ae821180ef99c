# Host programs. They reuse core, hal and mapstore; host-only helpers (PNG) live in tools/common.
add_subdirectory(common)
add_subdirectory(sim)
add_subdirectory(eval)
add_subdirectory(place)

add_executable(dub4-sim sim_main.cpp)
target_link_libraries(dub4-sim PRIVATE dub4_cli dub4_progress dub4_sim dub4_host dub4_warnings Threads::Threads)

add_executable(dub4-import import_main.cpp)
target_link_libraries(dub4-import PRIVATE dub4_cli dub4_progress dub4_host dub4_hal dub4_warnings)

add_executable(dub4-vo vo_main.cpp)
target_link_libraries(dub4-vo PRIVATE dub4_cli dub4_progress dub4_core dub4_hal dub4_host dub4_warnings)

add_executable(dub4-map map_main.cpp)
target_link_libraries(dub4-map PRIVATE dub4_cli dub4_progress dub4_core dub4_hal dub4_host dub4_mapstore dub4_warnings)
