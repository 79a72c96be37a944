#!/usr/bin/env bash
# Set-up, build and the full test suite: the README's test command and what CI runs (.ci/run).
# Tests that need ../shared (or $POSEMEND_SHARED) skip with a message when it is absent.
#
# Two builds by default, each in its own folder:
#   release   Release, the default options (x86-64 baseline, kernels chosen at run time:
#             nn/kernels.h), all tests                          ($POSEMEND_BUILD_DIR, default build)
#   sanitize  clang, AddressSanitizer + UndefinedBehaviorSanitizer, -march=native (POSEMEND_NATIVE:
#             the compiler may contract and vectorise every file differently for this CPU, and
#             Eigen's packets are as wide as the CPU's, which is what breaks exact float
#             comparisons between code paths) (build-fuzz): every test but the browser viewer's,
#             the whole-data-set statistics, the source checks and the cross builds, then every
#             libFuzzer target of tests/fuzz replayed on fixed inputs by scripts/fuzz.sh (any
#             finding fails). One build serves both, so the libraries are compiled with
#             sanitizers once.
# Issue 15 asked for three (native, portable, sanitizers); a separate GCC -march=native build took
# CI to 1126 s (stop 23) against the 15-minute budget, so the native code generation is tested in
# the sanitize build, and the GCC native build runs on request:
#   native    Release, POSEMEND_NATIVE=ON with GCC, all tests but the cross builds (build-native)
#   asan      GCC's ASan+UBSan (POSEMEND_SANITIZE=ON), all tests but the viewer's (build-asan)
# POSEMEND_CI_BUILDS selects the builds, in order (default "release sanitize");
# POSEMEND_CMAKE_ARGS adds CMake arguments to every build. A failing build or test in any of
# them fails the script; every selected build still runs, and one summary line per build is
# printed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."

builds=${POSEMEND_CI_BUILDS:-release sanitize}
for b in $builds; do
  case "$b" in
    release | sanitize | native | asan) ;;
    *) echo "test: POSEMEND_CI_BUILDS: unknown build '$b' (expected some of: release sanitize native asan)" >&2
       exit 2 ;;
  esac
done
[[ -n "${builds// /}" ]] || { echo "test: POSEMEND_CI_BUILDS selects no build" >&2; exit 2; }

scripts/setup.sh
# The viewer's npm packages (infer/viewer), which the build bundles into the page; without them
# the page is not built and the viewer tests skip.
scripts/setup_viewer.sh --npm || echo "test: viewer packages unavailable; the viewer tests will skip"

# What only the tests or the sanitize build use installs in the background while the first build
# compiles (on a fresh machine, about a minute of unpacking): the ONNX tests' node packages,
# Debian's chromium for the viewer's test, clang for the sanitize build, and the cross compilers
# and wine for tests/test_cross.cpp (the Windows and aarch64 libraries, run in the release build
# only). One job, in order, so that two apt-get never run at once. wait_installs waits for it (and
# prints its log) before the first test run or the sanitize build.
install_log=$(mktemp "${TMPDIR:-/tmp}/posemend-test-installs.XXXXXX")
(
  scripts/setup_node.sh || echo "test: node packages unavailable; the ONNX runtime tests will skip"
  scripts/setup_viewer.sh --browser || echo "test: chromium unavailable; the viewer tests will skip"
  if [[ " $builds " == *" sanitize "* ]]; then
    scripts/setup.sh --fuzz || echo "test: scripts/setup.sh --fuzz failed"
  fi
  if [[ " $builds " == *" release "* ]]; then
    scripts/setup.sh --cross || echo "test: scripts/setup.sh --cross failed; the cross-build tests will skip"
  fi
) >"$install_log" 2>&1 &
install_pid=$!
wait_installs() {
  [[ -n $install_pid ]] || return 0
  local t0 line
  t0=$(date +%s)
  wait "$install_pid" || true
  install_pid=""
  echo "test: === background installs ==="
  cat "$install_log"
  rm -f "$install_log"
  line=$(printf 'test: %-8s %-6s %4ds waited for them after the first build' installs done $(($(date +%s) - t0)))
  summary+=("$line")
  echo "$line"
}

jobs=$(nproc)
# ccache (installed by setup.sh) makes a rebuild of unchanged files free; paths are taken relative
# to the checkout's parent so that clones side by side share the cache. A fresh machine starts
# with an empty cache and builds everything.
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(cd .. && pwd)}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  # The tests' precompiled header (tests/CMakeLists.txt) is cacheable only with these.
  export CCACHE_SLOPPINESS=${CCACHE_SLOPPINESS:-pch_defines,time_macros,include_file_mtime,include_file_ctime}
fi
summary=()
failed=0

# run_build NAME DIR CTEST_EXCLUDE CMAKE_ARGS...: configure, build, test; records one summary line.
run_build() {
  local name=$1 dir=$2 exclude=$3
  shift 3
  local t0 t1 t2 status=ok what=""
  t0=$(date +%s)
  echo "test: === $name build in $dir ==="
  # Ninja (setup.sh installs it): its scheduler starts a target's compiles before the libraries it
  # links are built, where CMake's Makefiles wait for them, which leaves one of two cores idle at
  # each library's last translation unit. A folder configured before keeps its own generator.
  local generator=()
  [[ ! -f "$dir/CMakeCache.txt" ]] && command -v ninja >/dev/null && generator=(-G Ninja)
  # Unity builds of the libraries (cmake/Options.cmake): CI starts cold, where they halve the
  # libraries' compile time.
  if ! cmake -S . -B "$dir" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release -DPOSEMEND_UNITY=ON "${launcher[@]}" "$@" ${POSEMEND_CMAKE_ARGS:-} ||
     ! cmake --build "$dir" -j"$jobs"; then
    status=FAILED; what="the build failed"
  fi
  t1=$(date +%s)
  wait_installs
  if [[ $status == ok ]]; then
    local args=(--test-dir "$dir" --output-on-failure -j"$jobs")
    [[ -n "$exclude" ]] && args+=(-E "$exclude")
    ctest "${args[@]}" || { status=FAILED; what="tests failed"; }
  fi
  t2=$(date +%s)
  local line
  line=$(printf 'test: %-8s %-6s build %4ds, tests %4ds  (%s)%s' "$name" "$status" $((t1 - t0)) \
         $((t2 - t1)) "$dir" "${what:+: $what}")
  summary+=("$line")
  echo "$line"
  [[ $status == ok ]] || failed=1
}

# run_fuzz: every fuzz target replayed on fixed inputs in the sanitize build (scripts/fuzz.sh).
run_fuzz() {
  local t0 status=ok line
  t0=$(date +%s)
  echo "test: === fuzz: scripts/fuzz.sh ${POSEMEND_CI_FUZZ_SECONDS:-10} ==="
  # The same inputs every run (seed 1, at most 1000 per target), so CI does not fail at random
  # on a finding nobody could have seen before submitting; longer runs belong outside CI.
  POSEMEND_FUZZ_TESTS=ON POSEMEND_FUZZ_SEED=${POSEMEND_FUZZ_SEED:-1} POSEMEND_FUZZ_RUNS=${POSEMEND_FUZZ_RUNS:-1000} \
    scripts/fuzz.sh "${POSEMEND_CI_FUZZ_SECONDS:-10}" || status=FAILED
  line=$(printf 'test: %-8s %-6s %4ds for the replays  (build-fuzz)' fuzz "$status" $(($(date +%s) - t0)))
  summary+=("$line")
  echo "$line"
  [[ $status == ok ]] || failed=1
}

sanitize_skip='^(CmuData\.EveryTrialParsesIsRigidAndAlignsItsAxes|Prepare\.CalibratedNoiseMatchesThePapersCorruptRow|FitNoise\.RecoversKnownParametersFromASimulation|FitNoise\.MsrActionFitSimulatesBackWithinTenPercent|CrossBuild\..*|Layering\.NoUpwardIncludes)$'
for b in $builds; do
  case "$b" in
    release) run_build release "${POSEMEND_BUILD_DIR:-build}" "" ;;
    # The configuration is scripts/fuzz.sh's (so that the replays reuse this build) plus the tests.
    # The viewer test drives node and chromium against the page; the sanitizers see nothing of it.
    # Left out here (they run in the release build): four statistics over whole data sets (every
    # CMU trial, read and prepared; two noise fits of 10^5-10^6 frames), 0.5-6 minutes each under
    # the sanitizers, whose code paths the smaller tests and the fuzzers already run instrumented;
    # the cross builds (tests/test_cross.cpp), which test other platforms' builds of the
    # library, not this build's code under the sanitizers; and the layering check, which reads
    # the sources with the preprocessor alone (the release build runs it).
    # POSEMEND_FUZZ_NATIVE=ON is scripts/fuzz.sh's switch for the same -march=native, so that
    # its configure step keeps this build's flags instead of rebuilding everything.
    sanitize)
      wait_installs
      if scripts/setup.sh --fuzz; then
        export POSEMEND_FUZZ_NATIVE=${POSEMEND_FUZZ_NATIVE:-ON}
        run_build sanitize build-fuzz "$sanitize_skip" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DPOSEMEND_FUZZ=ON \
          -DPOSEMEND_TESTS=ON -DPOSEMEND_VIEWER_TESTS=OFF -DPOSEMEND_BENCHMARKS=OFF -DPOSEMEND_NATIVE="$POSEMEND_FUZZ_NATIVE"
        run_fuzz
      else
        summary+=("test: sanitize FAILED: scripts/setup.sh --fuzz could not install clang"); failed=1
      fi ;;
    # Benchmarks are timed in the release build only; these builds do not compile them. The cross
    # builds (tests/test_cross.cpp) build other platforms' libraries, not this build's code.
    native) run_build native build-native '^CrossBuild\..*$' -DPOSEMEND_NATIVE=ON -DPOSEMEND_BENCHMARKS=OFF ;;
    asan) run_build asan build-asan "" -DPOSEMEND_SANITIZE=ON -DPOSEMEND_BENCHMARKS=OFF -DPOSEMEND_VIEWER_TESTS=OFF ;;
  esac
done

echo "test: ===== summary ====="
printf '%s\n' "${summary[@]}"
if ((failed)); then
  echo "test: FAILED"
  exit 1
fi
echo "test: all builds passed"
