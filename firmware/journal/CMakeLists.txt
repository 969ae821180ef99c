# The pod journal: new experiences and path memory written to a separate SQLite file by a writer thread
# the frame loop never waits for (docs/JOURNAL.md). Links mapstore for the landmark BLOB and the
# journal format the host merge reads; hal only for its header-only Status.
add_library(dub4_journal pod_journal.cpp journal_writer.cpp sqlite_heap.cpp)
target_include_directories(dub4_journal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dub4_journal PUBLIC dub4_mapstore SQLite::SQLite3 Threads::Threads PRIVATE dub4_warnings)
