#!/usr/bin/env bash
# Runs the default build's numerical test binaries (nn, the dispatched kernels, half-precision and int8
# inference, Savitzky-Golay, filters, the pose pipeline) under qemu-x86_64 emulating an Intel
# Haswell: AVX2 and FMA, no AVX-512, so the run-time dispatch (nn/kernels.h) takes its avx2 path.
# It shows that the suite's exact comparisons and derived tolerances hold on such a CPU too, not
# only on the AVX-512 machine that builds them. A manual check (78 s of emulation on 2026-12-20, too
# long for every CI run; tests/test_nn_dispatch.cpp's DispatchQemu tests run a short version in the suite);
# the README gives the last result.
# Usage: scripts/check_haswell.sh [BUILD_DIR]   (default build; any build with POSEMEND_NATIVE=OFF,
#        the default, e.g. scripts/test.sh's build-portable). Needs qemu-user (scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-build}
if ! command -v qemu-x86_64 >/dev/null; then
  echo "check_haswell: qemu-x86_64 not found (Debian: apt-get install qemu-user)" >&2
  exit 1
fi
if ! grep -q '^POSEMEND_NATIVE:BOOL=OFF$' "$dir/CMakeCache.txt" 2>/dev/null; then
  echo "check_haswell: $dir is a -march=native build or none (cmake -S . -B $dir -DPOSEMEND_NATIVE=OFF)" >&2
  exit 1
fi
files=(test_nn_dispatch test_half_model test_int8_weights test_nn_gemm test_nn_layers test_nn_model test_nn_optim test_nn_parallel test_savgol
       test_filters test_pipeline)
cmake --build "$dir" -j"$(nproc)" --target posemend_tests
# Every test is in one executable (tests/CMakeLists.txt): each file's suites, named in its
# TEST/TEST_F/TEST_P lines, select its tests (a TEST_P suite runs under its instantiation's prefix).
failed=0
for f in "${files[@]}"; do
  filter=$(grep -ohE '^ *TEST(_F|_P)?\(\w+' "tests/$f.cpp" | sed -E 's/.*\(//' | sort -u | sed -E 's|.*|&.*:*/&.*|' | paste -sd:)
  log="$dir/tests/$f.haswell.log"
  start=$(date +%s)
  if env -u POSEMEND_ISA POSEMEND_EXPECT_ISA=avx2 qemu-x86_64 -cpu Haswell "$dir/tests/posemend_tests" --gtest_brief=1 \
       --gtest_filter="$filter" > "$log" 2>&1; then
    result=passed
  else
    result=FAILED
    failed=1
  fi
  echo "check_haswell: $f $result under qemu -cpu Haswell ($(tail -n 1 "$log"); $(($(date +%s) - start)) s; log $log)"
done
exit "$failed"
