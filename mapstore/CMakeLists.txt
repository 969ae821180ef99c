# SQLite experience graph and the compressed pod map bundle arrive with issue #4; see mapstore/README.md.
add_library(dub4_mapstore INTERFACE)
target_include_directories(dub4_mapstore INTERFACE ${PROJECT_SOURCE_DIR})
