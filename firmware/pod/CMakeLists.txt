# The pod runtime: camera, pipeline, CAN output, heartbeat; the dub4 executable wires it.
add_library(dub4_pod pod_runtime.cpp pod_records.cpp can_publisher.cpp journal_recorder.cpp rate_limited_log.cpp run_pod.cpp)
target_include_directories(dub4_pod PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_pod PUBLIC dub4_cli dub4_pipeline dub4_pod_config dub4_journal dub4_can_messages dub4_can dub4_hal PRIVATE dub4_warnings)
# While the configuration or calibration is refused: the FAULT heartbeat before exit (issue 14).
target_sources(dub4_pod PRIVATE refused_status.cpp)
