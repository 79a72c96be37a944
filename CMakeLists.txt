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

# One folder, one target. mocap and nn depend on Eigen (and OpenMP) only; train and infer
# build on both; infer never links train.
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
