# Cross build for 64-bit ARM (the Cortex-A cores of automotive ECUs) with Debian's cross compiler
# (g++-aarch64-linux-gnu) and the target's libraries from Debian multiarch (libopencv-core-dev:arm64,
# libsqlite3-dev:arm64, libgtest-dev:arm64, libpng-dev:arm64, libjpeg-dev:arm64). Eigen is headers
# only and comes from the build machine's libeigen3-dev. scripts/cross-aarch64.sh installs all of it
# and uses this file; docs/ECU.md says what runs and what is compared.
#
#   cmake -S . -B build-aarch64 -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64-linux-gnu.cmake
#
# Test programs (ctest, gtest discovery, and the host tools the tests start) run under QEMU user mode
# (qemu-aarch64 from Debian's qemu-user or qemu-user-static) with Debian's arm64 libc.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(DUB4_CROSS_TRIPLE aarch64-linux-gnu)
set(CMAKE_C_COMPILER ${DUB4_CROSS_TRIPLE}-gcc)
set(CMAKE_CXX_COMPILER ${DUB4_CROSS_TRIPLE}-g++)

# Debian multiarch: the target's headers and libraries live beside the build machine's, under
# /usr/include/aarch64-linux-gnu and /usr/lib/aarch64-linux-gnu; architecture-independent headers
# (opencv4's, Eigen's, gtest's) stay in /usr/include. The cross compiler searches the multiarch
# folders itself; CMake's find_* are kept to the target's libraries and the shared headers.
set(CMAKE_LIBRARY_ARCHITECTURE ${DUB4_CROSS_TRIPLE})
set(CMAKE_FIND_ROOT_PATH /usr/${DUB4_CROSS_TRIPLE})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
# BOTH: the root path first, then the normal prefixes (/usr), where CMAKE_LIBRARY_ARCHITECTURE picks
# lib/aarch64-linux-gnu. /usr/lib/x86_64-linux-gnu is never searched (it is not this architecture's
# multiarch folder), so a library for the wrong machine cannot be found.
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
set(CMAKE_IGNORE_PATH /usr/lib/x86_64-linux-gnu /usr/include/x86_64-linux-gnu)
# pkg-config (if anything asks it) reads the target's .pc files only.
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/${DUB4_CROSS_TRIPLE}/pkgconfig:/usr/share/pkgconfig)

# The emulator. No -L sysroot: the aarch64 dynamic loader and libc are Debian's libc6:arm64 (every
# :arm64 library above depends on it), at /lib/ld-linux-aarch64.so.1 and /lib/aarch64-linux-gnu,
# where QEMU finds them as an arm64 machine would. (With -L /usr/aarch64-linux-gnu QEMU would take
# the cross package's loader but the multiarch libc: two glibc builds in one process, whose shared
# private state, e.g. the thread-stack cache, does not match; pthread_create then loops for ever.)
find_program(DUB4_QEMU_AARCH64 NAMES qemu-aarch64 qemu-aarch64-static)
if(DUB4_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR ${DUB4_QEMU_AARCH64})
endif()
