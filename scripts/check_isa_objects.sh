#!/usr/bin/env bash
# Checks that the per-instruction-set objects of the run-time dispatch (nn/*_avx2.cpp,
# nn/*_avxvnni.cpp, nn/*_avx512.cpp, nn/*_avx512bf16.cpp, nn/*_avx512vnni.cpp; nn/kernels.h) define no weak or unique symbol that other objects could share:
# an inline function or template instantiated there is compiled with AVX2/AVX-512 flags, and if the
# linker kept that copy for the portable code, a CPU without those sets would fault in it. Symbols
# of the ISA's own namespaces (avx2::, avx512::, the renamed Eigen posemend_eigen_avx*) are
# theirs alone; type information objects are data, not code. Usage: check_isa_objects.sh OBJECT... (other objects are ignored).
# (one argument with ;-separated paths also works). Exit 77 (skipped) without nm.
set -euo pipefail
command -v nm >/dev/null || { echo "check_isa_objects: nm not found: skipped"; exit 77; }
checked=0
bad=0
# CMake passes $<TARGET_OBJECTS:...> as one ;-separated argument: split it.
objects=()
for arg in "$@"; do
  IFS=';' read -r -a parts <<< "$arg"
  objects+=("${parts[@]}")
done
for obj in "${objects[@]}"; do
  case "$obj" in
    *_avx2.cpp.o | *_avx2.cpp.obj | *_avxvnni.cpp.o | *_avxvnni.cpp.obj | *_avx512.cpp.o | *_avx512.cpp.obj | \
      *_avx512bf16.cpp.o | *_avx512bf16.cpp.obj | *_avx512vnni.cpp.o | *_avx512vnni.cpp.obj) ;;
    *) continue ;;
  esac
  checked=$((checked + 1))
  shared=$(nm -C --defined-only "$obj" | awk '$2 ~ /^[WVu]$/' |
           grep -v -e 'posemend_eigen_avx' -e '::avx2::' -e '::avx512::' -e 'DW\.ref\.__gxx_personality' \
                   -e ' V typeinfo for ' -e ' V typeinfo name for ' || true)
  if [[ -n "$shared" ]]; then
    echo "check_isa_objects: $obj defines symbols the portable code could share:"
    echo "$shared"
    bad=1
  fi
done
echo "check_isa_objects: $checked ISA objects checked"
((checked > 0)) || { echo "check_isa_objects: no per-instruction-set object given"; exit 1; }
exit "$bad"
