#!/usr/bin/env bash
# The main job end to end: set-up, build, then convert the CMU data it finds to Kinect17 CSV
# and print a summary. Usage: scripts/demo.sh [CMU_DIR] [OUT_DIR]
#   CMU_DIR defaults to ../shared/data/cmu (or $POSEMEND_SHARED/data/cmu); OUT_DIR to out/demo.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cmu=${1:-${POSEMEND_SHARED:-../shared}/data/cmu}
out=${2:-out/demo}
if [[ ! -d "$cmu" ]]; then
  echo "demo: no CMU folder at '$cmu'; pass one: scripts/demo.sh /path/to/cmu (DIR/subjects/SS/SS.asf)" >&2
  exit 2
fi
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target posemend
mkdir -p "$out"
build/cli/posemend convert --cmu "$cmu" --out-dir "$out/csv" --fps 30
