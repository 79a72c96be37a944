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
# -O2 for nn, where the tests spend their time (training and GEMM loops), -O1 for everything
# else, which costs far more to compile instrumented than it runs. Measured on the unity batches
# (clang 14, user+sys CPU seconds of one compile, O2 -> O1): a batch of 8 test files 105 -> 59,
# mocap 80 -> 44, train 59 -> 39, infer's runtime 37 -> 33, the command line 24 -> 20.
# The test suite's own sources (posemend_tests, posemend_test_support and the precompiled header
# they share) are compiled without the fuzzer's coverage instrumentation: it only guides
# libFuzzer, which never runs them. They keep ASan and UBSan and -O1, so every check of theirs
# still runs instrumented. Measured on two test batches (user+sys CPU seconds of one compile,
# with -> without, the same quiet machine, alternating): 31.6 -> 28.8 and 38.6 -> 35.4. -O0 for
# them cut a batch to about 16 CPU-s but made the tests that compute in code compiled into the
# test executable about three times slower (EvalProtocol.HonestFiguresOnASmallRealSet 36 -> 123 s,
# NnGemm.NetworkShapes 28 -> 87 s, one ctest -j2 run each on the same loaded machine): a loss.
set(_posemend_test_target "$<OR:$<STREQUAL:$<TARGET_PROPERTY:NAME>,posemend_tests>,$<STREQUAL:$<TARGET_PROPERTY:NAME>,posemend_test_support>>")
string(REPLACE "," "$<COMMA>" _posemend_sanitizers "${POSEMEND_FUZZ_SANITIZERS}")
target_compile_options(posemend_codegen INTERFACE
  "$<IF:${_posemend_test_target},-fsanitize=${_posemend_sanitizers},-fsanitize=fuzzer-no-link$<COMMA>${_posemend_sanitizers}>"
  -fno-sanitize-recover=all -fno-omit-frame-pointer -gline-tables-only
  "$<IF:$<STREQUAL:$<TARGET_PROPERTY:NAME>,posemend_nn>,-O2,-O1>")
target_link_options(posemend_codegen INTERFACE -fsanitize=${POSEMEND_FUZZ_SANITIZERS})
# GCC's -Wno-maybe-uninitialized (cmake/Options.cmake) is unknown to clang.
target_compile_options(posemend_warnings INTERFACE -Wno-unknown-warning-option)
