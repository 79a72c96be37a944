#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz, clang, ASan + UBSan) in build-fuzz and runs each for
# SECONDS on seeds from tests/data and, when present, ../shared (never copied into the
# repository). Exits non-zero on any crash, sanitizer report, leak, timeout or out-of-memory,
# naming the target and the reproducer. Everything it writes (corpora, logs, reproducers) goes
# to a temporary folder outside the repository, kept only when something was found.
#
# Usage: scripts/fuzz.sh SECONDS [TARGET...]      (default: every target but model_h5)
#   TARGET: asf amc bvh pose_csv msr mapping point_rows sensor_json stream config model artifact checkpoint, or model_h5 (the
#   raw HDF5 bytes: mostly libhdf5's own parser, whose findings are not counted; see README).
# Environment: POSEMEND_SHARED (default ../shared), POSEMEND_FUZZ_BUILD_DIR (build-fuzz),
#   POSEMEND_FUZZ_WORK (a folder to keep corpora in between runs; default a fresh temporary one),
#   POSEMEND_FUZZ_NICE (niceness of the fuzzing processes, default 0), POSEMEND_FUZZ_RUNS (also
#   stop each target after this many executions), POSEMEND_FUZZ_RSS_MB (default 2048),
#   POSEMEND_FUZZ_TESTS=ON (also configure the test suite in the same build: scripts/test.sh's
#   sanitize stage builds and runs it there before fuzzing), POSEMEND_FUZZ_NATIVE=ON (compile for
#   this CPU, -march=native: scripts/test.sh's sanitize stage; default OFF).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
if (($# < 1)) || ! [[ $1 =~ ^[0-9]+$ ]]; then
  echo "usage: scripts/fuzz.sh SECONDS [TARGET...]" >&2
  exit 2
fi
seconds=$1
shift
all=(asf amc bvh pose_csv msr mapping point_rows sensor_json stream config model artifact checkpoint)
targets=("$@")
((${#targets[@]})) || targets=("${all[@]}")
for t in "${targets[@]}"; do
  [[ " ${all[*]} model_h5 " == *" $t "* ]] || { echo "fuzz: unknown target '$t' (${all[*]} model_h5)" >&2; exit 2; }
done
if ! command -v clang++ > /dev/null || ! command -v clang > /dev/null; then
  echo "fuzz: clang is missing; run scripts/setup.sh --fuzz" >&2
  exit 2
fi

# ---- build (only the libraries the targets link) ----
build=${POSEMEND_FUZZ_BUILD_DIR:-build-fuzz}
launcher=()
if command -v ccache > /dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
  -DPOSEMEND_FUZZ=ON -DPOSEMEND_TESTS="${POSEMEND_FUZZ_TESTS:-OFF}" -DPOSEMEND_VIEWER_TESTS=OFF \
  -DPOSEMEND_BENCHMARKS=OFF -DPOSEMEND_NATIVE="${POSEMEND_FUZZ_NATIVE:-OFF}" "${launcher[@]}" > /dev/null
cmake --build "$build" -j"$(nproc)" --target $(printf 'fuzz_%s ' "${targets[@]}")

# ---- seeds ----
shared=${POSEMEND_SHARED:-$root/../shared}
work=${POSEMEND_FUZZ_WORK:-}
fresh_work=0
if [[ -z $work ]]; then
  work=$(mktemp -d "${TMPDIR:-/tmp}/posemend-fuzz.XXXXXX")
  fresh_work=1
fi
case $work in "$root"/*) echo "fuzz: POSEMEND_FUZZ_WORK must be outside the repository" >&2; exit 2 ;; esac
mkdir -p "$work"
seeds=$work/seeds
rm -rf "$seeds"
mkdir -p "$seeds"
add() {  # add TARGET FILE...: copies existing files into the target's seed folder
  local t=$1
  shift
  mkdir -p "$seeds/$t"
  for f in "$@"; do [[ -f $f ]] && cp "$f" "$seeds/$t/" || true; done
}
head_seed() {  # head_seed TARGET LINES FILE...: the first LINES lines of each file
  local t=$1 n=$2
  shift 2
  mkdir -p "$seeds/$t"
  for f in "$@"; do [[ -f $f ]] && head -n "$n" "$f" > "$seeds/$t/$(basename "$f")" || true; done
}
fd=tests/data/fuzz
add asf tests/data/asf/*.asf
add amc tests/data/asf/*.amc $fd/amc/*
add bvh tests/data/bvh/*.bvh
add pose_csv $fd/pose_csv/*
add msr tests/data/msr/*.txt
add mapping configs/skeletons/*.tsv
add point_rows tests/data/sensors/*.txt tests/data/sensors/*.csv tests/data/msr/*.txt
add sensor_json tests/data/sensors/*.json tests/data/sensors/openpose/*.json
add stream $fd/stream/*
add config configs/*.json $fd/config/*
add model $fd/model/*
add checkpoint $fd/checkpoint/*
# The artifact's seeds are written by its target (small models; no binary files in git).
if [[ " ${targets[*]} " == *" artifact "* ]]; then
  mkdir -p "$seeds/artifact"
  POSEMEND_FUZZ_WRITE_SEEDS=$seeds/artifact "$build/tests/fuzz/fuzz_artifact"
fi
mkdir -p "$seeds/model_h5"
amc_skeleton=$root/tests/data/asf/tiny.asf
if [[ -d $shared/data ]]; then
  echo "fuzz: seeds from $shared"
  add asf "$shared"/data/cmu/subjects/*/*.asf
  if [[ -f $shared/data/cmu/subjects/02/02.asf ]]; then
    amc_skeleton=$shared/data/cmu/subjects/02/02.asf
    # Whole frames and a truncated last frame (the lenient completion path).
    head_seed amc 100 "$shared"/data/cmu/subjects/02/02_0[1-4].amc
    head -n 50 "$shared/data/cmu/subjects/02/02_05.amc" > "$seeds/amc/02_05_cut.amc"
  fi
  for f in "$shared"/data/bvh/*.bvh; do  # the hierarchy and 3 frames, with the frame count to match
    [[ -f $f ]] || continue
    awk '/^Frames:/ {print "Frames: 3"; next} {print} /^Frame Time:/ {n = NR} n && NR >= n + 3 {exit}' "$f" > "$seeds/bvh/$(basename "$f")"
  done
  msr=("$shared"/data/kinect/msr-action3d/a0[1-3]_s01_e01_skeleton3D.txt)
  head_seed msr 100 "${msr[@]}"
  # CSVs as `posemend convert` writes them, when a regular build has the tool.
  for tool in build/cli/posemend "${POSEMEND_BUILD_DIR:-build}/cli/posemend"; do
    if [[ -x $tool && -f $shared/data/cmu/subjects/02/02_01.amc ]]; then
      if "$tool" convert "$shared/data/cmu/subjects/02/02.asf" "$shared/data/cmu/subjects/02/02_01.amc" --fps 30 \
           --out "$work/02_01.csv" > /dev/null 2>&1; then
        head -n $((2 + 17 * 3)) "$work/02_01.csv" > "$seeds/pose_csv/02_01.csv"
        # Stream lines from the same frames (x y z qx qy qz qw confidence per joint).
        awk -F, 'NR > 2 { row = row (row == "" ? "" : ",") $3 "," $4 "," $5 "," $6 "," $7 "," $8 "," $9 "," $10;
                          if (++n % 17 == 0) { print row > (dir "/cmu_" n / 17 ".csv"); row = "" } }' dir="$seeds/stream" "$work/02_01.csv"
        rm -f "$work/02_01.csv"
      fi
      break
    fi
  done
else
  echo "fuzz: no shared data at $shared; hand-made seeds only"
fi

# ---- run ----
declare -A max_len=([asf]=16384 [amc]=8192 [bvh]=16384 [pose_csv]=8192 [msr]=4096 [mapping]=4096 [point_rows]=8192 [sensor_json]=16384 [stream]=4096
                    [config]=4096 [model]=8192 [artifact]=16384 [checkpoint]=4096 [model_h5]=16384)
nice_level=${POSEMEND_FUZZ_NICE:-0}
runs=()
[[ -n ${POSEMEND_FUZZ_RUNS:-} ]] && runs=(-runs="$POSEMEND_FUZZ_RUNS")
# A fixed seed (POSEMEND_FUZZ_SEED) with a fixed number of runs replays the same inputs every
# time: CI uses that, so a green fuzz stage stays green (a slower machine runs a prefix of them).
[[ -n ${POSEMEND_FUZZ_SEED:-} ]] && runs+=(-seed="$POSEMEND_FUZZ_SEED")
failed=()
printf '%-11s %12s %8s  %s\n' target executions exec/s result
for t in "${targets[@]}"; do
  corpus=$work/corpus/$t artifacts=$work/artifacts/$t log=$work/logs/$t.log
  mkdir -p "$corpus" "$artifacts" "$work/logs"
  dict=()
  [[ -f tests/fuzz/dict/$t.dict ]] && dict=(-dict="tests/fuzz/dict/$t.dict")
  set +e
  POSEMEND_FUZZ_ASF=$amc_skeleton nice -n "$nice_level" "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" "${runs[@]}" \
    -max_len="${max_len[$t]}" -rss_limit_mb="${POSEMEND_FUZZ_RSS_MB:-2048}" -timeout=10 "${dict[@]}" -print_final_stats=1 \
    -artifact_prefix="$artifacts/" "$corpus" "$seeds/$t" > "$log" 2>&1
  rc=$?
  set -e
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  if ((rc == 0)); then
    printf '%-11s %12s %8s  %s\n' "$t" "${execs:-?}" "${rate:-?}" ok
  else
    repro=$(ls -t "$artifacts" 2> /dev/null | head -1)
    printf '%-11s %12s %8s  %s\n' "$t" "${execs:-?}" "${rate:-?}" "FAILED (exit $rc)"
    echo "---- fuzz_$t: last lines of $log" >&2
    grep -E "ERROR|SUMMARY|runtime error|what\(\)|terminate|property violated|Test unit written" "$log" | head -20 >&2 || tail -30 "$log" >&2
    if [[ -n $repro ]]; then
      echo "reproducer: $artifacts/$repro" >&2
      echo "rerun: POSEMEND_FUZZ_ASF=$amc_skeleton $build/tests/fuzz/fuzz_$t $artifacts/$repro" >&2
    fi
    [[ $t == model_h5 ]] || failed+=("$t")
  fi
done
if ((${#failed[@]})); then
  echo "fuzz: FAILED: ${failed[*]} (logs, corpora and reproducers kept in $work)" >&2
  exit 1
fi
if ((fresh_work)); then rm -rf "$work"; else echo "fuzz: corpora kept in $work"; fi
echo "fuzz: ${#targets[@]} targets, ${seconds}s each, no findings"
