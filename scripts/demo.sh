#!/usr/bin/env bash
# The main job end to end: set-up, build, then on the data it finds:
#   1. convert every CMU trial to Kinect17 CSV and summarise it;
#   2. prepare the training file (clean + corrupted features) and print the corruption figures;
#   3. train three denoisers with the fast config (3-fold cross-validation, then the final
#      model), on occlusions + displacements, occlusions only and displacements only;
#   4. evaluate them on the held-out subjects against the input and classic filters, and on
#      real Kinect frames; then the same model trained and tested on the paper's random-frame
#      split, to measure that split's leakage;
#   4c. the honest protocol: held-out subjects 49, 17, 16, 10, 124 (dance, acrobatics, martial
#      arts, sport, walking), the sensor noise fitted to real Kinect recordings and training-only
#      augmentation (configs/prepare_sensor.json); a fast model trained on the sensor variant,
#      one on the paper's noise, and the live model itself (configs/sensor.json: residual,
#      occlusion-aware, a causal window of 9 frames, its bones projected and its own One Euro
#      filter; about 80 s on 2 cores), against classic filters tuned on training subjects only
#      (its settings come from `posemend sweep --config configs/sweep_sensor*.json` and validation
#      subjects: README, Results: the live model);
#   5. write the report (report.md with SVG figures);
#   6. denoise one real Kinect recording and inspect the real recordings' occlusions (when present);
#   7. write the browser viewer's page for one corrupted CMU walk (ground truth, input, denoised).
# Without the CMU data (no CMU_DIR) it trains nothing: it denoises a recording it has with the
# default model that ships in the repository (models/live.pmd, no --model): a real Kinect
# recording of MSR Action3D when ../shared has them, else the synthetic Kinect v2 walk of
# tests/data/walk; writes the viewer page for it and says which steps it skipped.
# Usage: scripts/demo.sh [CMU_DIR] [OUT_DIR]
#   CMU_DIR defaults to $POSEMEND_SHARED/data/cmu (POSEMEND_SHARED defaults to ../shared);
#   OUT_DIR to out/demo.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# The viewer's npm packages and chromium (step 7); without them the rest still runs.
scripts/setup_viewer.sh || echo "demo: viewer packages unavailable; step 7 will be skipped"
shared=${POSEMEND_SHARED:-../shared}
cmu=${1:-$shared/data/cmu}
out=${2:-out/demo}
start=$(date +%s)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target posemend
mkdir -p "$out"
pm=build/cli/posemend
msr="$shared/data/kinect/msr-action3d"

# The viewer's page for a viewer JSON, when the page is built (step 7 and the no-data path).
write_viewer_page() {  # JSON
  if [[ -f build/viewer/viewer.bundle.js ]]; then
    rm -rf "$out/viewer"
    $pm view "$1" --no-serve --out "$out/viewer"
    echo "to serve it (in-browser denoising takes an ONNX model of the paper's formulation): $pm view $1 (127.0.0.1)"
  else
    echo "demo: viewer page skipped (the page is not built: run scripts/setup_viewer.sh and build)"
  fi
}

# No CMU data: the default model on a recording the demo has, nothing trained.
if [[ ! -d "$cmu" ]]; then
  echo "demo: no CMU folder at '$cmu' (pass one: scripts/demo.sh /path/to/cmu, DIR/subjects/SS/SS.asf)"
  echo "demo: SKIPPED steps 1-5 (convert, prepare, train, evaluate, report) and step 7's CMU walk: they need the CMU data"
  echo
  if [[ -f "$msr/a05_s01_e01_skeleton3D.txt" ]]; then
    echo "== 6. denoise a real Kinect recording (MSR Action3D a05_s01_e01) with the default model =="
    rec=("$msr/a05_s01_e01_skeleton3D.txt")
    name=kinect_a05_s01_e01
  else
    echo "demo: no MSR Action3D recordings at '$msr': the synthetic Kinect v2 walk of tests/data/walk instead (not a recording of a person)"
    echo "== 6. denoise a synthetic Kinect v2 walk (tests/data/walk/walk_kinect_v2.txt) with the default model =="
    rec=(tests/data/walk/walk_kinect_v2.txt --layout kinect-v2)
    name=walk_kinect_v2
  fi
  $pm denoise "${rec[@]}" --compare --out "$out/$name.json"   # the model's own filter (One Euro)
  $pm denoise "${rec[@]}" --out "$out/$name.bvh"
  if [[ -d "$msr" ]]; then
    echo
    echo "== 6b. inspect: occlusions in real Kinect v1 recordings (MSR Action3D) =="
    $pm inspect "$msr" --json "$out/msr_occlusions.json"
  fi
  echo
  echo "== 7. the browser viewer: the denoised recording (input and denoised) =="
  write_viewer_page "$out/$name.json"
  echo
  echo "demo: done without training data in $(( $(date +%s) - start )) s; outputs in $out/ (the default model: models/MODEL_CARD.md)"
  exit 0
fi
echo "== 1. convert: CMU -> Kinect17 CSV (30 Hz) =="
$pm convert --cmu "$cmu" --out-dir "$out/csv" --fps 30
echo
echo "== 2. prepare: the training file =="
$pm prepare --cmu "$cmu" --out "$out/cmu.h5"
echo
echo "== 3. train: configs/fast.json on each noise =="
for noise in both occlusions displacements; do
  rm -rf "$out/runs/$noise"
  $pm train --config configs/fast.json --set /data/input=$noise --data "$out/cmu.h5" --out "$out/runs/$noise" --quiet |
    grep -E "^(cross-validation|wrote)"
done
echo
echo "== 4. evaluate on the held-out subjects =="
$pm evaluate --models "$out"/runs/{both,occlusions,displacements}/model.h5 --data "$out/cmu.h5" --json "$out/evaluation.json" --quiet
echo
echo "== 4b. the paper's random-frame split (leaks neighbouring frames into the test set) =="
rm -rf "$out/runs/both-random-frames"
$pm train --config configs/fast.json --set /data/input=both --set /data/split=random_frames \
  --set /cross_validation/group=frame --data "$out/cmu.h5" --out "$out/runs/both-random-frames" --quiet |
  grep -E "^(cross-validation|wrote)"
$pm evaluate --models "$out/runs/both-random-frames/model.h5" --data "$out/cmu.h5" --split random_frames \
  --no-deployment --no-kinect --json "$out/evaluation_random_frames.json" --quiet | sed -n '1,12p'
echo
echo "== 4c. the honest protocol: unseen motion types, sensor noise, filters tuned on training subjects =="
$pm prepare --cmu "$cmu" --out "$out/sensor.h5" --config configs/prepare_sensor.json | tail -n 3
for run in sensor:configs/fast_sensor.json both:configs/fast.json live:configs/sensor.json; do
  rm -rf "$out/honest/${run%%:*}"
  $pm train --config "${run#*:}" --data "$out/sensor.h5" --out "$out/honest/${run%%:*}" --quiet |
    grep -E "^(cross-validation|wrote)"
done
$pm evaluate --models "$out"/honest/{live,sensor,both}/model.h5 --data "$out/sensor.h5" --json "$out/evaluation_honest.json" --quiet
echo
echo "== 5. report =="
$pm report --eval "$out/evaluation.json" --runs "$out"/runs/{both,occlusions,displacements} --out "$out/report"
if [[ -d "$msr" ]]; then
  echo
  echo "== 6. denoise a real Kinect recording (MSR Action3D a05_s01_e01) =="
  $pm denoise --model "$out/runs/both/model.h5" "$msr/a05_s01_e01_skeleton3D.txt" --filter sg-causal --compare \
    --out "$out/kinect_a05_s01_e01.json"
  $pm denoise --model "$out/runs/both/model.h5" "$msr/a05_s01_e01_skeleton3D.txt" --filter sg-causal \
    --out "$out/kinect_a05_s01_e01.bvh"
  echo
  echo "== 6b. inspect: occlusions in real Kinect v1 recordings (MSR Action3D) =="
  $pm inspect "$shared/data/kinect/msr-action3d" --json "$out/msr_occlusions.json"
fi
echo
echo "== 7. the browser viewer: a corrupted CMU walk (02_01), ground truth / input / denoised =="
walk="$cmu/subjects/02/02_01.amc"
if [[ -f "$walk" && -f build/viewer/viewer.bundle.js ]]; then
  $pm denoise --model "$out/runs/both/model.h5" "$cmu/subjects/02/02.asf" "$walk" --fps 30 --corrupt both \
    --filter sg --compare --out "$out/walk_02_01.json"
  write_viewer_page "$out/walk_02_01.json"
else
  echo "demo: skipped (needs $walk and the built page; run scripts/setup_viewer.sh and build)"
fi
echo
echo "demo: done in $(( $(date +%s) - start )) s on $(nproc) cores ($(lscpu | sed -n 's/^Model name: *//p')); outputs in $out/"
echo "report: $out/report/report.md"
