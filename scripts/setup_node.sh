#!/usr/bin/env bash
# Installs what the ONNX export tests (tests/test_onnx.cpp) use to check exported models with
# an independent runtime, only what is missing (idempotent):
#   tests/onnx/node_modules/onnxruntime-node   (version pinned in tests/onnx/package.json)
#   python3-onnx (Debian), for onnx.checker, if the distribution has it
# Usage: scripts/setup_node.sh
# The tests skip, naming what is missing, when these are absent.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dir="$here/tests/onnx"

if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "setup_node: node and npm are needed (Debian: apt-get install nodejs npm)" >&2
  exit 1
fi

want="$(node -p "require('$dir/package.json').dependencies['onnxruntime-node']")"
have=""
if [[ -f "$dir/node_modules/onnxruntime-node/package.json" ]]; then
  have="$(node -p "require('$dir/node_modules/onnxruntime-node/package.json').version")"
fi
if [[ "$have" == "$want" ]]; then
  echo "setup_node: onnxruntime-node $have present"
else
  echo "setup_node: installing onnxruntime-node $want into tests/onnx"
  # The package's install script otherwise downloads a GPU build (and fails offline); the CPU
  # binary ships inside the package.
  (cd "$dir" && ONNXRUNTIME_NODE_INSTALL=skip npm install --no-audit --no-fund)
fi
# Loads it once, so a broken install fails here rather than in the tests.
(cd "$dir" && node -e "require('onnxruntime-node'); console.log('setup_node: onnxruntime-node loads')")

if /usr/bin/python3 -c "import onnx" 2>/dev/null; then
  echo "setup_node: python3-onnx present"
elif [[ "$(apt-cache policy python3-onnx 2>/dev/null)" =~ Candidate:\ [0-9] ]]; then
  echo "setup_node: installing python3-onnx"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends python3-onnx
else
  echo "setup_node: python3-onnx is not available here; the tests check the model file without onnx.checker"
fi
