# The pod's configuration: one parameter table over the modules' Config structs, read from YAML (the
# subset reader in core/common/yaml_text.h), overridden from the command line, validated and costed in bytes before init.
# Uses the journal's capacity struct from its header only; the journal library itself is not linked.
add_library(dub4_pod_config
  param_table.cpp
  param_value.cpp
  pod_config.cpp
  pod_config_yaml.cpp
  pod_config_validate.cpp
  memory_budget.cpp
)
target_include_directories(dub4_pod_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_pod_config PUBLIC dub4_core dub4_mapstore dub4_runtime opencv_core_only PRIVATE dub4_warnings)

# Command-line flags from one table per command (parser and --help), for the dub4 command and the
# host tools alike. Standard library only.
add_library(dub4_cli cli_flags.cpp)
target_include_directories(dub4_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_cli PRIVATE dub4_warnings)
