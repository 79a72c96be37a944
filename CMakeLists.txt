cmake_minimum_required(VERSION 3.25)
project(posemend VERSION 0.1.0 LANGUAGES C CXX)

# Release by default: training and the throughput floors are meaningless in Debug.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(POSEMEND_NATIVE "Compile everything with -march=native (the default build runs on any x86-64 and picks its kernels at run time)" OFF)
option(POSEMEND_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(POSEMEND_OPENMP "OpenMP for the offline code's loops (train/prepare.cpp); the runtime never uses it" ON)
option(POSEMEND_TESTS "Build the GoogleTest suite" ON)
option(POSEMEND_BENCHMARKS "Build the benchmarks" ON)
option(POSEMEND_RUNTIME_ONLY "Build only the runtime and the C library, libposemend (no HDF5, tools, tests or benchmarks): the cross builds of cmake/toolchains" OFF)
option(POSEMEND_FUZZ "Build the libFuzzer targets of tests/fuzz (clang only; scripts/fuzz.sh)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(cmake/Options.cmake)
include(cmake/Dependencies.cmake)
include(cmake/Fuzz.cmake)
include(cmake/Revision.cmake)
include(cmake/IncludeRoots.cmake)

# One folder, one target (core: three small ones). core is the base; mocap and nn build on it
# and Eigen (and OpenMP) only, never on each other; train and infer build on all of them; infer
# never links train. Each target's include root holds its public headers only
# (cmake/IncludeRoots.cmake), so an include against this order fails to compile, and the ctest
# Layering.NoUpwardIncludes (scripts/check_layering.py) checks the order itself.
add_subdirectory(core)
add_subdirectory(mocap)
add_subdirectory(nn)
add_subdirectory(infer)
if(POSEMEND_RUNTIME_ONLY)
  # libposemend alone, for another platform (cmake/toolchains, scripts/cross.sh): its consumer
  # test is tests/capi/consumer, built against the installed library by tests/test_cross.cpp.
  return()
endif()
add_subdirectory(train)
add_subdirectory(cli)

if(POSEMEND_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(POSEMEND_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(POSEMEND_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
