#!/usr/bin/env bash
# Reproduces the default model that ships in the repository, models/live.pmd (its card:
# models/MODEL_CARD.md), from the CMU data:
#   1. prepare the honest protocol's training file (configs/prepare_sensor.json: the sensor noise
#      fitted to real Kinect recordings, mirror / bone-scale / speed augmentation with
#      position-derived rotations, subjects 49, 17, 16, 10 and 124 held out);
#   2. train the live model (configs/sensor.json: occlusion-aware residual, causal window of 9
#      frames; about 5 minutes on 2 cores);
#   3. export it as the deployment artifact in fp16 (the shipped file) and in fp32 (to measure what
#      fp16 costs);
#   4. evaluate the trained model and both artifacts on the held-out subjects, against the classic
#      filters tuned on the training subjects, and on the real Kinect frames when present (MSR
#      subjects 6-10, which the selection of the settings did not read).
#   4b. denoise the synthetic walk of tests/data/walk with both artifacts and print their largest
#      difference.
# With --repeat it trains a second time into OUT_DIR/runs/live-repeat and compares the two fp32
# artifacts byte for byte (determinism at the same thread count; POSEMEND_THREADS=1 for another).
# With --install it copies OUT_DIR/live.pmd over models/live.pmd (then update the card's
# figures from OUT_DIR/evaluation.txt).
#
# Usage: scripts/train_default.sh [--repeat] [--install] [CMU_DIR] [OUT_DIR]
#   CMU_DIR defaults to $POSEMEND_SHARED/data/cmu (POSEMEND_SHARED defaults to ../shared);
#   OUT_DIR to out/default. The build folder is $POSEMEND_BUILD_DIR (default build; configured
#   here if absent); training threads $POSEMEND_THREADS (default 2, the config's).
set -euo pipefail
cd "$(dirname "$0")/.."
repeat=0
install=0
args=()
for a in "$@"; do
  case "$a" in
    --repeat) repeat=1 ;;
    --install) install=1 ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | grep '^#' | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "train_default: unknown option '$a' (expected --repeat, --install)" >&2; exit 2 ;;
    *) args+=("$a") ;;
  esac
done
shared=${POSEMEND_SHARED:-../shared}
cmu=${args[0]:-$shared/data/cmu}
out=${args[1]:-out/default}
build=${POSEMEND_BUILD_DIR:-build}
threads=${POSEMEND_THREADS:-2}
if [[ ! -d "$cmu/subjects" ]]; then
  echo "train_default: no CMU folder at '$cmu' (expected DIR/subjects/SS/SS.asf); pass one: scripts/train_default.sh /path/to/cmu" >&2
  exit 2
fi
[[ -f "$build/CMakeCache.txt" ]] || cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j2 --target posemend
pm=$build/cli/posemend
mkdir -p "$out"
start=$(date +%s)

echo "== 1. prepare: configs/prepare_sensor.json =="
$pm prepare --cmu "$cmu" --out "$out/sensor.h5" --config configs/prepare_sensor.json

train_live() {  # DIR: trains configs/sensor.json into it and exports its fp32 artifact
  local dir=$1 t0
  t0=$(date +%s)
  $pm train --config configs/sensor.json --data "$out/sensor.h5" --out "$dir" --threads "$threads" --force --quiet |
    grep -E "^(cross-validation|wrote)"
  echo "trained $dir in $(( $(date +%s) - t0 )) s on $threads threads"
  $pm export "$dir/model.h5" --out "$dir/live_fp32.pmd"
}
echo
echo "== 2. train: configs/sensor.json ($threads threads) =="
train_live "$out/runs/live"

echo
echo "== 3. export: the fp16 deployment artifact =="
$pm export "$out/runs/live/model.h5" --out "$out/live.pmd" --precision fp16
ls -l "$out/live.pmd" "$out/runs/live/live_fp32.pmd"

echo
echo "== 4. evaluate on the held-out subjects (the trained model, its fp32 and fp16 artifacts) =="
# The Kinect analogs on MSR subjects 6-10: the selection (README, Results: the live model) read
# subjects 1-5 only.
$pm evaluate --models "$out/runs/live/model.h5" "$out/runs/live/live_fp32.pmd" "$out/live.pmd" --data "$out/sensor.h5" \
  --msr-subjects 6-10 --json "$out/evaluation.json" | tee "$out/evaluation.txt"

echo
echo "== 4b. fp16 against fp32 on one recording (the synthetic Kinect v2 walk of tests/data/walk) =="
walk=tests/data/walk/walk_kinect_v2.txt
for a in "$out/runs/live/live_fp32.pmd" "$out/live.pmd"; do
  $pm denoise --model "$a" "$walk" --layout kinect-v2 --filter sg-causal --convention native --out "$a.walk.csv" >/dev/null
done
# The largest difference of positions (m, columns 3-5) and quaternion components (6-9) of the two
# CSVs (same rows, same order; comment and header lines skipped).
paste -d, "$out/runs/live/live_fp32.pmd.walk.csv" "$out/live.pmd.walk.csv" | awk -F, '
  /^#|^frame/ { next }
  { for (c = 3; c <= 9; ++c) { d = $c - $(c + 10); if (d < 0) d = -d; if (c <= 5 && d > p) p = d; if (c > 5 && d > q) q = d } }
  END { printf "fp16 - fp32 on %s: positions at most %.3g mm, quaternion components at most %.3g\n", "'"$walk"'", p * 1000, q }'

if (( repeat )); then
  echo
  echo "== 5. determinism: the same training again =="
  train_live "$out/runs/live-repeat"
  if cmp "$out/runs/live/live_fp32.pmd" "$out/runs/live-repeat/live_fp32.pmd"; then
    echo "train_default: the two trainings gave the same bytes (fp32 artifacts identical, $threads threads)"
  else
    echo "train_default: the two trainings differ (see cmp above)"
  fi
fi
if (( install )); then
  cp "$out/live.pmd" models/live.pmd
  echo "train_default: installed $out/live.pmd as models/live.pmd; update models/MODEL_CARD.md from $out/evaluation.txt"
fi
echo
echo "train_default: done in $(( $(date +%s) - start )) s; outputs in $out/"
