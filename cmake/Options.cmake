# Warning and code-generation flags, carried by interface targets that every project target
# links privately, so that dependencies (included as SYSTEM) never see them.
add_library(posemend_warnings INTERFACE)
target_compile_options(posemend_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Woverloaded-virtual
  -Wnull-dereference -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough
  # GCC 12 reports its own avx512 intrinsics as maybe-uninitialized when Eigen inlines them.
  -Wno-maybe-uninitialized)

add_library(posemend_codegen INTERFACE)
if(POSEMEND_NATIVE)
  # GCC 12.2 with -march=native (and -march=x86-64-v4) on this AVX-512 machine miscompiles a
  # struct of doubles {x, x, 0, 0, ...} passed by value: the callee receives {x, x, x, x}. The
  # fault is in the SLP vectoriser's constant building; turning it off avoids it (Eigen's
  # kernels use intrinsics, not the auto-vectoriser). tests/test_filters.cpp
  # (Filters.ToolchainPassesSmallDoubleAggregatesIntact) pins it.
  target_compile_options(posemend_codegen INTERFACE -march=native -fno-tree-slp-vectorize)
endif()
if(POSEMEND_SANITIZE)
  target_compile_options(posemend_codegen INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(posemend_codegen INTERFACE -fsanitize=address,undefined)
endif()
