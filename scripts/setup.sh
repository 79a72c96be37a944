#!/usr/bin/env bash
# Installs what posemend needs from Debian's packages, only what is missing (idempotent).
# Usage: scripts/setup.sh [--bench] [--fuzz] [--cross]   (--bench adds what the PyTorch comparison
# needs, --fuzz clang with libFuzzer and llvm-symbolizer for scripts/fuzz.sh, --cross the
# cross compilers and wine for tests/test_cross.cpp: libposemend for Windows and aarch64)
set -euo pipefail
pkgs=(build-essential cmake ninja-build ccache libeigen3-dev libhdf5-dev hdf5-tools nlohmann-json3-dev libgtest-dev
      googletest python3-numpy python3-h5py python3-scipy python3-onnx
      mono-mcs mono-runtime qemu-user
      openmpi-bin libopenmpi-dev)  # MPI: sweep --runner mpi and data-parallel train --runner mpi
for arg in "$@"; do
  case $arg in
    --bench) pkgs+=(python3-torch) ;;
    --fuzz) pkgs+=(clang libclang-rt-14-dev libomp-14-dev llvm) ;;
    --cross) pkgs+=(g++-mingw-w64-x86-64-posix wine wine64 g++-aarch64-linux-gnu) ;;
    *) echo "setup: unknown argument '$arg' (expected --bench, --fuzz or --cross)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all Debian packages present"
fi
