# Pure algorithms: no files, SQLite, CAN or threads; caller-owned buffers only.
# Every .cpp under core/ belongs to the library (folders: camera, common, eval, features, geometry,
# image, vo), so adding an algorithm needs no edit here.
file(GLOB_RECURSE DUB4_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(dub4_core ${DUB4_CORE_SOURCES})
target_include_directories(dub4_core PUBLIC ${PROJECT_SOURCE_DIR})
# OpenCV core for its universal intrinsics (one SIMD source for x86 and ARM NEON).
target_link_libraries(dub4_core PUBLIC Eigen3::Eigen opencv_core_only PRIVATE dub4_warnings)
# Lets tests forbid Eigen heap use at run time (Eigen::internal::set_is_malloc_allowed(false)); every
# user of core sees the same definition so the check is consistent across translation units.
target_compile_definitions(dub4_core PUBLIC EIGEN_RUNTIME_NO_MALLOC)
