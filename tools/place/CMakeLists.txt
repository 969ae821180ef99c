# dub4-place: place recognition between image sequences (FAB-MAP against naive Bayes).
# The evaluation (sequences, description, precision-recall, report) is a library so tests link it.
add_library(dub4_place_eval
  image_sequence.cpp
  place_recognition.cpp
  precision_recall.cpp
  place_report.cpp
)
target_include_directories(dub4_place_eval PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_place_eval PUBLIC dub4_host dub4_core dub4_hal dub4_eval_report PRIVATE dub4_warnings)

add_executable(dub4-place place_main.cpp)
target_link_libraries(dub4-place PRIVATE dub4_place_eval dub4_cli dub4_progress dub4_mapstore dub4_host dub4_warnings)
