# Debian's packages: libeigen3-dev, libopencv-core-dev, libsqlite3-dev, libgtest-dev, libpng-dev, libjpeg-dev.
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Debian's libopencv-core-dev ships no CMake package config: find core by hand.
find_path(OPENCV_CORE_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
find_library(OPENCV_CORE_LIBRARY opencv_core REQUIRED)
add_library(opencv_core_only INTERFACE)
target_include_directories(opencv_core_only SYSTEM INTERFACE ${OPENCV_CORE_INCLUDE_DIR})
target_link_libraries(opencv_core_only INTERFACE ${OPENCV_CORE_LIBRARY})

find_package(SQLite3 REQUIRED)
find_package(PNG REQUIRED)   # host tools only
find_package(JPEG REQUIRED)  # host tools only (dub4-place reads JPEG image folders)
if(DUB4_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
