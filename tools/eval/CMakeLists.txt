# The evaluation report (HTML and JSON) that dub4-eval writes. Plain presentation code: it depends on
# nothing but the standard library, so tests can build it without the localiser.
add_library(dub4_eval_report
  eval_report.cpp
  report_aggregate.cpp
  report_charts.cpp
  report_html.cpp
  report_maps.cpp
  report_svg.cpp
)
target_include_directories(dub4_eval_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_eval_report PRIVATE dub4_warnings)

# Accuracy as thesis §7.4.3 measures it: poses carried through the experience graph to one reference
# experience (global), beside the node-local measure. Host-side scoring over core's graph and the map DB.
add_library(dub4_eval_accuracy global_accuracy.cpp)
target_include_directories(dub4_eval_accuracy PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_eval_accuracy PUBLIC dub4_eval_report dub4_mapstore dub4_core PRIVATE dub4_warnings)

# The dub4-eval executable (linking dub4_eval_report) is added below by the evaluation work.
add_executable(dub4-eval eval_main.cpp localise_log.cpp relocalise.cpp)
target_link_libraries(dub4-eval PRIVATE dub4_cli dub4_progress dub4_eval_accuracy dub4_eval_report dub4_pod dub4_pipeline dub4_host dub4_mapstore dub4_hal dub4_core
                                        dub4_warnings)
