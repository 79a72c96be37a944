# Cross-compiling libposemend for 64-bit Arm Linux with Debian's cross gcc (g++-aarch64-linux-gnu;
# scripts/setup.sh --cross installs it); the result runs under qemu-aarch64 (qemu-user) with
# -L /usr/aarch64-linux-gnu. Used with -DPOSEMEND_RUNTIME_ONLY=ON: see scripts/cross.sh and
# tests/test_cross.cpp.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
