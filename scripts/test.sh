#!/usr/bin/env bash
# Set-up, build and the full test suite: the README's test command and what CI runs.
# Tests that need ../shared (or $POSEMEND_SHARED) skip with a message when it is absent.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# Node packages for the ONNX tests (an independent runtime); without them those tests skip.
scripts/setup_node.sh || echo "test: node packages unavailable; the ONNX runtime tests will skip"
# The viewer's npm packages and Debian's chromium (infer/viewer, tests/viewer); without them the
# page is not built and the viewer tests skip.
scripts/setup_viewer.sh || echo "test: viewer packages unavailable; the viewer tests will skip"
build=${POSEMEND_BUILD_DIR:-build}
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release ${POSEMEND_CMAKE_ARGS:-}
cmake --build "$build" -j"$(nproc)"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)"
