#!/usr/bin/env bash
# Set-up for benchmarks/bench_train_vs_torch (NOT for the tests): installs Debian's PyTorch 1.13
# (python3-torch), which /work/shared/bench/torch_reference.py needs, with the pthread build of
# OpenBLAS as the system BLAS (libopenblas0-pthread: Debian's torch does its fp32 Linear layers
# through libblas.so.3, and without OpenBLAS that is the reference BLAS, ~30x slower, which is
# not the baseline the shared figures describe). Idempotent: installs only what is missing.
#   bash benchmarks/setup_bench.sh
set -euo pipefail
need=()
/usr/bin/python3 -c 'import torch' >/dev/null 2>&1 || need+=(python3-torch)
dpkg-query -W -f='${Status}' libopenblas0-pthread 2>/dev/null | grep -q 'install ok installed' || need+=(libopenblas0-pthread)
if [ ${#need[@]} -eq 0 ]; then
  echo "setup_bench: python3-torch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)') and libopenblas0-pthread already installed"
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
echo "setup_bench: installing ${need[*]}"
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
/usr/bin/python3 -c 'import torch; print("setup_bench: torch", torch.__version__)'
echo "setup_bench: libblas.so.3 -> $(readlink -f /usr/lib/x86_64-linux-gnu/libblas.so.3)"
