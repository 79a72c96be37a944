# POSEMEND_FUZZ: libFuzzer targets for every reader (tests/fuzz/fuzz_*.cpp), built with clang in a
# build folder of their own (scripts/fuzz.sh uses build-fuzz). Every project library is compiled
# with the fuzzer's coverage instrumentation plus AddressSanitizer and UndefinedBehaviorSanitizer
# (through posemend_codegen, which every project target links); the targets link libFuzzer's
# main. Only the libraries the targets need are built when the `posemend_fuzz` target is built.
if(NOT POSEMEND_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "POSEMEND_FUZZ=ON needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++ "
                      "-DCMAKE_C_COMPILER=clang (Debian: apt-get install clang libclang-rt-14-dev, or scripts/setup.sh --fuzz)")
endif()
if(POSEMEND_SANITIZE)
  message(FATAL_ERROR "POSEMEND_FUZZ=ON already builds with ASan+UBSan; leave POSEMEND_SANITIZE off")
endif()
# UBSan findings abort (libFuzzer then reports them as crashes with a reproducer); float
# division by zero and casts of out-of-range floats are part of -fsanitize=undefined's
# defaults here only where clang enables them.
set(POSEMEND_FUZZ_SANITIZERS address,undefined)
# -O1 for the libraries the tests spend little time in and that cost the most to compile
# instrumented; -O2 for nn (the tests' training and GEMM loops) and the tests. Measured on
# the unity batches (clang 14, user+sys CPU seconds of one compile, O2 -> O1): mocap 80 -> 44,
# train 59 -> 39, infer's runtime 37 -> 33, the command line 24 -> 20. (The list is joined with
# $<SEMICOLON> so that target_compile_options keeps the expression whole.)
set(_posemend_fuzz_o1_targets posemend_mocap posemend_runtime posemend_infer posemend_train posemend)
list(JOIN _posemend_fuzz_o1_targets "$<SEMICOLON>" _posemend_fuzz_o1)
target_compile_options(posemend_codegen INTERFACE -fsanitize=fuzzer-no-link,${POSEMEND_FUZZ_SANITIZERS}
  -fno-sanitize-recover=all -fno-omit-frame-pointer -gline-tables-only
  "$<IF:$<IN_LIST:$<TARGET_PROPERTY:NAME>,${_posemend_fuzz_o1}>,-O1,-O2>")
target_link_options(posemend_codegen INTERFACE -fsanitize=${POSEMEND_FUZZ_SANITIZERS})
# GCC's -Wno-maybe-uninitialized (cmake/Options.cmake) is unknown to clang.
target_compile_options(posemend_warnings INTERFACE -Wno-unknown-warning-option)
