cmake_minimum_required(VERSION 3.25)
project(dub4 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(DUB4_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(DUB4_BUILD_TESTS "Build the GoogleTest suite" ON)

include(cmake/Dependencies.cmake)

# Warnings apply to our code only; third-party headers are SYSTEM includes.
add_library(dub4_warnings INTERFACE)
target_compile_options(dub4_warnings INTERFACE -Wall -Wextra -Werror)
if(DUB4_SANITIZE)
  target_compile_options(dub4_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(dub4_warnings INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(core)
add_subdirectory(hal)
add_subdirectory(mapstore)
add_subdirectory(firmware)
add_subdirectory(tools)
add_subdirectory(bench)
if(DUB4_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
