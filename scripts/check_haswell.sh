#!/usr/bin/env bash
# Runs the portable build's numerical test binaries (nn, Savitzky-Golay, filters, the pose
# pipeline) under qemu-x86_64 emulating an Intel Haswell: AVX2 and FMA, no AVX-512. It shows that
# the suite's exact comparisons and derived tolerances hold on such a CPU too, not only on the
# AVX-512 machine that builds them. A manual check (the emulation takes minutes, too long for
# every CI run); the README gives the last result.
# Usage: scripts/check_haswell.sh [PORTABLE_BUILD_DIR]   (default build-portable, as scripts/test.sh
#        makes it: -DPOSEMEND_NATIVE=OFF). Needs qemu-user (Debian: apt-get install qemu-user).
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-build-portable}
if ! command -v qemu-x86_64 >/dev/null; then
  echo "check_haswell: qemu-x86_64 not found (Debian: apt-get install qemu-user)" >&2
  exit 1
fi
if ! grep -q '^POSEMEND_NATIVE:BOOL=OFF$' "$dir/CMakeCache.txt" 2>/dev/null; then
  echo "check_haswell: $dir is not a portable build (cmake -S . -B $dir -DPOSEMEND_NATIVE=OFF)" >&2
  exit 1
fi
tests=(test_nn_gemm test_nn_layers test_nn_model test_nn_optim test_nn_parallel test_savgol test_filters
       test_pipeline)
cmake --build "$dir" -j"$(nproc)" --target "${tests[@]}"
failed=0
for t in "${tests[@]}"; do
  start=$(date +%s)
  if qemu-x86_64 -cpu Haswell "$dir/tests/$t" --gtest_brief=1 > "$dir/tests/$t.haswell.log" 2>&1; then
    result=passed
  else
    result=FAILED
    failed=1
  fi
  echo "check_haswell: $t $result under qemu -cpu Haswell ($(tail -n 1 "$dir/tests/$t.haswell.log"); $(($(date +%s) - start)) s; log $dir/tests/$t.haswell.log)"
done
exit "$failed"
