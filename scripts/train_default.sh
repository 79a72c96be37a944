#!/usr/bin/env bash
# Reproduces the default model that ships in the repository, infer/models/live.pmd (its card:
# infer/models/MODEL_CARD.md), from the CMU data:
#   1. prepare the honest protocol's training file (configs/prepare_sensor.json: the sensor noise
#      fitted to real Kinect recordings, mirror / bone-scale / speed augmentation with
#      position-derived rotations, subjects 49, 17, 16, 10 and 124 held out);
#   2. train the live model (configs/sensor.json: occlusion-aware residual, causal window of 9
#      frames; about 5 minutes on 2 cores);
#   3. export it as the deployment artifact in fp16 (the shipped file) and in fp32 (to measure what
#      fp16 costs);
#   4. evaluate the trained model and both artifacts on the held-out subjects, against the classic
#      filters tuned on the training subjects, and on the real Kinect frames when present.
# With --repeat it trains a second time into OUT_DIR/runs/live-repeat and compares the two fp32
# artifacts byte for byte (determinism at the same thread count).
# With --install it copies OUT_DIR/live.pmd over infer/models/live.pmd (then update the card's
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
    -h|--help) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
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
$pm evaluate --models "$out/runs/live/model.h5" "$out/runs/live/live_fp32.pmd" "$out/live.pmd" --data "$out/sensor.h5" \
  --json "$out/evaluation.json" | tee "$out/evaluation.txt"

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
  cp "$out/live.pmd" infer/models/live.pmd
  echo "train_default: installed $out/live.pmd as infer/models/live.pmd; update infer/models/MODEL_CARD.md from $out/evaluation.txt"
fi
echo
echo "train_default: done in $(( $(date +%s) - start )) s; outputs in $out/"
