# One GoogleTest executable, posemend_tests; data-dependent tests find ../shared through
# POSEMEND_SHARED (default: the shared/ folder beside the checkout) and skip when it is absent.
find_package(GTest REQUIRED)
include(GoogleTest)
set(POSEMEND_SHARED_DEFAULT "${PROJECT_SOURCE_DIR}/../shared")

# The helpers every test may use, compiled once.
add_library(posemend_test_support STATIC ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/support/synthetic_prepared.cpp ${CMAKE_CURRENT_SOURCE_DIR}/support/test_models.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/support/c_consumer.cpp)
target_include_directories(posemend_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(posemend_test_support PUBLIC posemend_train posemend_infer posemend_mocap GTest::gtest
  PRIVATE posemend_warnings)
# On the one source that uses them, not the target: the target's flags also compile the
# precompiled header below, and GCC uses a header only where the same macros are defined.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp PROPERTIES COMPILE_DEFINITIONS
  "POSEMEND_SHARED_DEFAULT=\"${POSEMEND_SHARED_DEFAULT}\";POSEMEND_SOURCE_DIR=\"${PROJECT_SOURCE_DIR}\";POSEMEND_TEST_DATA=\"${CMAKE_CURRENT_SOURCE_DIR}/data\";POSEMEND_BINARY=\"$<TARGET_FILE:posemend>\"")

# The tests' own code (posemend_tests, posemend_test_support and their precompiled header) at -O1
# in optimised GCC and clang builds; the libraries keep the build type's level, and the tests'
# heavy computing runs in them. Measured on this suite (GCC 12, the 8 unity batches of the tests
# compiled cold, user+sys CPU seconds, -j2): -O3 190 -> -O1 120; the whole ctest was no slower
# (144 s summed test time at -O1 against 171 at -O3 on a busier machine; NnGemm, EvalProtocol,
# StreamSoak and HalfModel's suites 12.4 -> 12.2 CPU-s). The precompiled header carries the
# optimisation level it was compiled with (GCC restores it when it loads one), so it must be
# compiled at the same level: the flag is on test_support, whose header the tests reuse. The
# sanitize build (POSEMEND_FUZZ, cmake/Fuzz.cmake) sets its own levels.
set(POSEMEND_TEST_OPT "-O1" CACHE STRING "Optimisation flag of the tests' own sources in optimised builds (empty: the build type's)")
if(POSEMEND_TEST_OPT AND NOT POSEMEND_FUZZ AND CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo|MinSizeRel)$")
  set(_posemend_test_opt ${POSEMEND_TEST_OPT})
else()
  set(_posemend_test_opt "")
endif()
target_compile_options(posemend_test_support PRIVATE ${_posemend_test_opt})

# One precompiled header of the heavy third-party headers (GoogleTest, nlohmann-json, Eigen, the
# standard library), built once with test_support and reused by every test: about half of a
# test's compile time was spent parsing them. Project headers stay out of it (they change).
# scripts/test.sh sets the ccache sloppiness a precompiled header needs.
option(POSEMEND_PCH "Precompile the third-party headers of the tests" ON)
if(POSEMEND_PCH)
  target_precompile_headers(posemend_test_support PRIVATE <gtest/gtest.h> <nlohmann/json.hpp> <Eigen/Dense>
    <algorithm> <cmath> <cstdint> <filesystem> <fstream> <map> <random> <sstream> <string> <vector>)
endif()
# The flags ccache needs to cache a compile that uses a precompiled header (its manual, section
# "Precompiled headers"); -Winvalid-pch says so when GCC cannot use it.
function(posemend_pch_flags target)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -fpch-preprocess -Winvalid-pch)
  elseif(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    target_compile_options(${target} PRIVATE "SHELL:-Xclang -fno-pch-timestamp")
  endif()
endfunction()
# The header is compiled once for a static library and used by executables: both are built
# with the compiler's default position-independence (no -fPIC / -fPIE of CMake's), which clang
# requires to match.
if(POSEMEND_PCH)
  posemend_pch_flags(posemend_test_support)
  set_target_properties(posemend_test_support PROPERTIES POSITION_INDEPENDENT_CODE OFF)
endif()
function(posemend_test_pch target)
  if(POSEMEND_PCH)
    target_precompile_headers(${target} REUSE_FROM posemend_test_support)
    posemend_pch_flags(${target})
    set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  endif()
endfunction()

# One executable, posemend_tests, holds every test_*.cpp (and the viewer's test when it is on): one
# link and one test discovery instead of one per file, and with POSEMEND_UNITY (scripts/test.sh)
# its sources compile in batches, so the templates they share (GoogleTest's, nlohmann-json's,
# Eigen's) are instantiated once per batch. Each file keeps its names in a namespace of its own
# (test_FILE, or posemend::test_FILE), so the files of a batch never see each other's helpers.
# Run one file's tests with --gtest_filter or ctest -R on their suite names.
file(GLOB POSEMEND_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# The sanitizer build of scripts/test.sh turns the viewer's test off: it drives node and chromium,
# which the sanitizers do not see.
option(POSEMEND_VIEWER_TESTS "Build and run the browser viewer's test (node, chromium)" ON)
if(POSEMEND_VIEWER_TESTS)
  list(APPEND POSEMEND_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/viewer/test_viewer.cpp)
endif()
add_executable(posemend_tests ${POSEMEND_TEST_SOURCES})
posemend_test_pch(posemend_tests)
target_compile_options(posemend_tests PRIVATE ${_posemend_test_opt})
# The sanitize build (POSEMEND_FUZZ) compiles them in batches of 16, where each batch's
# instantiations of the shared templates cost more (instrumented). Measured there (clang 14,
# libraries built, `ninja tests/posemend_tests` after removing the batches' objects, -j2, the
# same quiet machine): batches of 8 (7) 119.6 s wall and 214 CPU-s, of 16 (4) 104.1 s and 189.
if(POSEMEND_FUZZ)
  set(_posemend_test_batch 16)
else()
  set(_posemend_test_batch 8)
endif()
set_target_properties(posemend_tests PROPERTIES UNITY_BUILD ${POSEMEND_UNITY} UNITY_BUILD_BATCH_SIZE ${_posemend_test_batch})
target_link_libraries(posemend_tests PRIVATE posemend_test_support GTest::gtest_main posemend_warnings)
add_dependencies(posemend_tests posemend)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC warns about a class whose base is in an anonymous namespace (a test of a fixture there)
  # unless the class is defined in the main file, which a file of a unity batch is not.
  target_compile_options(posemend_tests PRIVATE -Wno-subobject-linkage)
endif()
gtest_discover_tests(posemend_tests DISCOVERY_TIMEOUT 120 TEST_FILTER "-CrossBuild.*" PROPERTIES TIMEOUT 600)
# The cross builds (tests/test_cross.cpp: the runtime compiled for Windows and aarch64, ~150 CPU-s
# cold) are the longest test by far: COST makes ctest -j start it first, also on a fresh machine
# with no timing history, so that the other tests fill the cores around it instead of it running
# alone at the end. A cold run under load took 221 s, hence the longer timeout.
gtest_discover_tests(posemend_tests DISCOVERY_TIMEOUT 120 TEST_FILTER "CrossBuild.*" PROPERTIES TIMEOUT 900 COST 10000)

# test_capi runs programs that are not built with the sanitizers (a C consumer, mono) against
# libposemend; in a sanitizer build they preload the runtimes the library needs (test_capi.cpp).
set(POSEMEND_SANITIZER_PRELOAD "")
if(POSEMEND_SANITIZE)
  foreach(runtime libasan.so libubsan.so)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=${runtime}
      OUTPUT_VARIABLE _path OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
    if(NOT IS_ABSOLUTE "${_path}" OR NOT EXISTS "${_path}")
      message(FATAL_ERROR "POSEMEND_SANITIZE: ${CMAKE_CXX_COMPILER} does not know where ${runtime} is")
    endif()
    list(APPEND POSEMEND_SANITIZER_PRELOAD "${_path}")
  endforeach()
  list(JOIN POSEMEND_SANITIZER_PRELOAD ":" POSEMEND_SANITIZER_PRELOAD)
endif()
# In the clang sanitizer build (POSEMEND_FUZZ=ON, scripts/test.sh's sanitize stage) the runtimes
# are linked statically into each executable, so a program built without them (mono, the C
# consumer) cannot load the instrumented libposemend at all: those two tests skip there, saying so.
if(POSEMEND_FUZZ)
  set(POSEMEND_EXTERNAL_PROGRAMS 0)
else()
  set(POSEMEND_EXTERNAL_PROGRAMS 1)
endif()
target_compile_definitions(posemend_test_support PUBLIC POSEMEND_EXTERNAL_PROGRAMS=${POSEMEND_EXTERNAL_PROGRAMS})
target_compile_definitions(posemend_tests PRIVATE POSEMEND_SANITIZER_PRELOAD="${POSEMEND_SANITIZER_PRELOAD}")

if(POSEMEND_VIEWER_TESTS)
  # The browser viewer (infer/viewer, `posemend view`): its test runs the node scripts beside it
  # (check_port.mjs: the JavaScript pipeline against the native one; browser_test.mjs: the page in
  # chromium) and leaves the browser's screenshot in this folder (viewer_screenshot.png).
  add_dependencies(posemend_tests posemend_viewer)
  get_target_property(POSEMEND_VIEWER_OUT posemend_viewer POSEMEND_VIEWER_OUT)
  target_compile_definitions(posemend_tests PRIVATE POSEMEND_VIEWER_BUILD_DIR="${POSEMEND_VIEWER_OUT}"
    POSEMEND_ARTIFACT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
endif()

# Run-time dispatch (nn/kernels.h): test_nn_dispatch.cpp reruns the executable under qemu-user with
# emulated CPUs, and test_capi.cpp runs the C consumer there; a -march=native build cannot run there.
target_compile_definitions(posemend_tests PRIVATE POSEMEND_TEST_BINARY="$<TARGET_FILE:posemend_tests>")
if(POSEMEND_NATIVE)
  target_compile_definitions(posemend_tests PRIVATE POSEMEND_NATIVE_BUILD)
endif()
# The check guards the builds that ship. The clang sanitizer build adds weak helpers of its own
# (std::function's destructor, __clang_call_terminate) to every object; it never runs on another
# CPU (its tests skip under qemu), so the check is not registered there.
if(POSEMEND_X86_KERNELS AND NOT POSEMEND_FUZZ)
  add_test(NAME Dispatch.IsaObjectsShareNoInlineCode
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/check_isa_objects.sh "$<TARGET_OBJECTS:posemend_nn>")
  set_tests_properties(Dispatch.IsaObjectsShareNoInlineCode PROPERTIES SKIP_RETURN_CODE 77)
endif()

# The Python binding (infer/python/posemend): unittest files in tests/python, run by Debian's
# python3 (/usr/bin/python3: python3-numpy and python3-h5py come from Debian's packages, and a
# python3 earlier on PATH, e.g. pyenv's, may lack them), against this build's libposemend and
# posemend tool. Without numpy or h5py the tests skip, saying which is missing. In a sanitizer
# build they skip: python3 is not built with the sanitizers, so it cannot load the instrumented
# library (the clang build links the runtimes into each executable; GCC's would need them
# preloaded into the interpreter); the release build runs them.
find_program(POSEMEND_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(POSEMEND_PYTHON3 NAMES python3)
# The floor "no production function over 120 lines" (issue 10): a plain scan of the C++ under
# core/, mocap/, nn/, train/, infer/ and cli/, nn's .inc kernels too, after the scanner's own probes
# of every shape of definition (scripts/check_function_length.py; about 1 CPU-s).
if(POSEMEND_PYTHON3)
  add_test(NAME Style.NoProductionFunctionOver120Lines
    COMMAND ${POSEMEND_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/check_function_length.py ${PROJECT_SOURCE_DIR})
endif()
# The layering (issue 10): every file of core/, nn/, mocap/ and infer/ preprocessed with only the
# folders its layer may include from (scripts/check_layering.py says which), so an upward
# include fails here even if the include roots of cmake/IncludeRoots.cmake were loosened. The
# preprocessor alone (-E), both cores: seconds, not a rebuild. Third-party headers as the build
# sees them: Eigen, HDF5, the generated revision header, OpenMP's flag.
if(POSEMEND_PYTHON3)
  get_target_property(_layering_eigen Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  set(_layering_args "")
  foreach(_dir ${_layering_eigen} ${HDF5_C_INCLUDE_DIRS} ${HDF5_INCLUDE_DIRS} ${POSEMEND_GENERATED_DIR})
    list(APPEND _layering_args --isystem ${_dir})
  endforeach()
  if(POSEMEND_OPENMP)
    foreach(_flag ${OpenMP_CXX_FLAGS})
      list(APPEND _layering_args --flag=${_flag})
    endforeach()
  endif()
  add_test(NAME Layering.NoUpwardIncludes
    COMMAND ${POSEMEND_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/check_layering.py --source-dir ${PROJECT_SOURCE_DIR}
            --cxx ${CMAKE_CXX_COMPILER} --jobs 2 ${_layering_args})
endif()
foreach(_suite binding prepared)
  set(_name Python.${_suite})
  if(POSEMEND_FUZZ OR POSEMEND_SANITIZE OR NOT POSEMEND_PYTHON3)
    set(_why "python3 not found")
    if(POSEMEND_FUZZ OR POSEMEND_SANITIZE)
      set(_why "a sanitizer build: python3 cannot load the instrumented libposemend (the release build runs this test)")
    endif()
    add_test(NAME ${_name} COMMAND sh -c "echo 'skipped: ${_why}'; exit 77")
  else()
    add_test(NAME ${_name} COMMAND ${POSEMEND_PYTHON3} -m unittest -v test_posemend_${_suite}
      WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(${_name} PROPERTIES ENVIRONMENT
      "POSEMEND_LIBRARY=$<TARGET_FILE:posemend_shared>;POSEMEND_BINARY=$<TARGET_FILE:posemend>;POSEMEND_SOURCE_DIR=${PROJECT_SOURCE_DIR};POSEMEND_BUILD_DIR=${PROJECT_BINARY_DIR};POSEMEND_CMAKE_COMMAND=${CMAKE_COMMAND};PYTHONDONTWRITEBYTECODE=1")
  endif()
  set_tests_properties(${_name} PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endforeach()
