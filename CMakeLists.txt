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
option(DUB4_TSAN "Build with ThreadSanitizer (scripts/sanitize.sh: the worker pool, journal and pod tests)" OFF)
# The libFuzzer targets (fuzz/, docs in fuzz/README.md): clang only; every library is built with
# coverage instrumentation, ASan and UBSan, and the fuzz_* programs link libFuzzer.
option(DUB4_FUZZ "Build the libFuzzer targets under fuzz/ (clang)" OFF)
if(DUB4_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DUB4_FUZZ=ON needs clang (libFuzzer): cmake -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
option(DUB4_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DUB4_BUILD_BENCH "Build the benchmarks" ON)

include(cmake/Dependencies.cmake)

# The same floating-point results on x86-64 and aarch64 (docs/ECU.md). aarch64 has fused multiply-add
# and GCC contracts a * b + c into it by default, and Eigen's NEON packets call it explicitly
# (pmadd, under __ARM_FEATURE_FMA); baseline x86-64 has no FMA. Unfused everywhere, the pod's float
# and double arithmetic rounds the same on both. (On x86-64 the flags would change nothing.)
option(DUB4_PORTABLE_FP "No FMA contraction on aarch64: the same floating-point results as x86-64" ON)
if(DUB4_PORTABLE_FP AND CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  add_compile_options(-ffp-contract=off -U__ARM_FEATURE_FMA)
endif()

# Warnings apply to our code only; third-party headers are SYSTEM includes.
add_library(dub4_warnings INTERFACE)
target_compile_options(dub4_warnings INTERFACE -Wall -Wextra -Werror)
if(DUB4_SANITIZE)
  # A UBSan report fails the test that caused it (by default UBSan prints and goes on).
  target_compile_options(dub4_warnings INTERFACE -fsanitize=address,undefined -fno-sanitize-recover=undefined
                         -fno-omit-frame-pointer)
  target_link_options(dub4_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(DUB4_TSAN)
  target_compile_options(dub4_warnings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(dub4_warnings INTERFACE -fsanitize=thread)
endif()

add_subdirectory(core)
add_subdirectory(hal)
add_subdirectory(mapstore)
add_subdirectory(firmware)
add_subdirectory(tools)
if(DUB4_BUILD_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(fuzz)
if(DUB4_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
