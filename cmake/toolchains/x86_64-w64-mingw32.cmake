# Cross-compiling libposemend for 64-bit Windows with Debian's mingw-w64 (g++-mingw-w64-x86-64-posix;
# scripts/setup.sh --cross installs it). Used with -DPOSEMEND_RUNTIME_ONLY=ON (the runtime and the
# C library, no tools): see scripts/cross.sh and tests/test_cross.cpp. The posix thread model is
# needed for std::thread and std::mutex.
set(CMAKE_SYSTEM_NAME Windows)
set(CMAKE_SYSTEM_PROCESSOR x86_64)
set(CMAKE_C_COMPILER x86_64-w64-mingw32-gcc-posix)
set(CMAKE_CXX_COMPILER x86_64-w64-mingw32-g++-posix)
set(CMAKE_RC_COMPILER x86_64-w64-mingw32-windres)
set(CMAKE_FIND_ROOT_PATH /usr/x86_64-w64-mingw32)
# Programs from the host; libraries and headers from the target's root only. The header-only
# dependencies (Eigen, nlohmann-json) are found through their CMake packages on the host
# (cmake/Dependencies.cmake gives them include folders of their own, never the host's /usr/include).
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
