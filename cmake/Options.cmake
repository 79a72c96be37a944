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
  # -ffp-contract=off: with FMA in the instruction set, GCC's default (fast) contracts a * b + c
  # into one fused operation wherever inlining happens to put the two together, so the same
  # inline function rounds differently in two places it is inlined into. libposemend and the CLI
  # link the same runtime objects, but the header code they inline (Eigen's quaternions, the
  # pipeline's small helpers) is compiled in each, and the C ABI then differed from StreamDenoiser
  # by one float ulp (1.2e-7 m) where the suite holds them equal (tests/test_capi.cpp). The
  # default build targets x86-64, which has no FMA, so it never contracts; the kernels use
  # explicit FMA intrinsics, which this flag leaves alone.
  target_compile_options(posemend_codegen INTERFACE -march=native -fno-tree-slp-vectorize -ffp-contract=off)
endif()
if(POSEMEND_SANITIZE)
  target_compile_options(posemend_codegen INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(posemend_codegen INTERFACE -fsanitize=address,undefined)
endif()

# Run-time dispatch (nn/kernels.h, nn/cpu_features.h). posemend_isa_sources(LIST_VAR) gives the
# files of LIST_VAR named *_avx2.cpp, *_avxvnni.cpp, *_avx512.cpp, *_avx512bf16.cpp and *_avx512vnni.cpp their instruction set's
# flags on x86-64, and removes them elsewhere. -fno-tree-slp-vectorize: the GCC 12 fault described
# above also appears with -march=x86-64-v4, i.e. with these sets; the loop vectoriser is unaffected.
# -ffp-contract=off and -fno-math-errno: see nn/elementwise.inc.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  set(POSEMEND_X86_KERNELS ON)
else()
  set(POSEMEND_X86_KERNELS OFF)
endif()
set(POSEMEND_AVX2_FLAGS -mavx2 -mfma -mf16c -fno-tree-slp-vectorize -ffp-contract=off -fno-math-errno)
set(POSEMEND_AVX512_FLAGS -mavx512f -mavx512bw -mavx512vl -mavx512dq -mavx2 -mfma -mf16c -fno-tree-slp-vectorize
  -ffp-contract=off -fno-math-errno)
set(POSEMEND_AVXVNNI_FLAGS ${POSEMEND_AVX2_FLAGS} -mavxvnni)
set(POSEMEND_AVX512BF16_FLAGS ${POSEMEND_AVX512_FLAGS} -mavx512bf16)
set(POSEMEND_AVX512VNNI_FLAGS ${POSEMEND_AVX512_FLAGS} -mavx512vnni)
function(posemend_isa_sources list_var)
  set(kept "")
  foreach(src ${${list_var}})
    if(src MATCHES "_avx2\\.cpp$" OR src MATCHES "_avxvnni\\.cpp$" OR src MATCHES "_avx512\\.cpp$" OR src MATCHES "_avx512bf16\\.cpp$"
       OR src MATCHES "_avx512vnni\\.cpp$")
      if(NOT POSEMEND_X86_KERNELS)
        continue()
      endif()
      if(src MATCHES "_avx2\\.cpp$")
        set_source_files_properties(${src} PROPERTIES COMPILE_OPTIONS "${POSEMEND_AVX2_FLAGS}")
      elseif(src MATCHES "_avxvnni\\.cpp$")
        set_source_files_properties(${src} PROPERTIES COMPILE_OPTIONS "${POSEMEND_AVXVNNI_FLAGS}")
      elseif(src MATCHES "_avx512bf16\\.cpp$")
        set_source_files_properties(${src} PROPERTIES COMPILE_OPTIONS "${POSEMEND_AVX512BF16_FLAGS}")
      elseif(src MATCHES "_avx512vnni\\.cpp$")
        set_source_files_properties(${src} PROPERTIES COMPILE_OPTIONS "${POSEMEND_AVX512VNNI_FLAGS}")
      else()
        set_source_files_properties(${src} PROPERTIES COMPILE_OPTIONS "${POSEMEND_AVX512_FLAGS}")
      endif()
    endif()
    list(APPEND kept ${src})
  endforeach()
  set(${list_var} ${kept} PARENT_SCOPE)
endfunction()

# Unity builds (CMake's UNITY_BUILD) of the libraries and the CLI: each target's sources compiled in
# batches of 8 per translation unit, so the heavy headers (Eigen, nlohmann-json, the standard
# library) are parsed and their templates instantiated once per batch. Measured on the four
# libraries (g++ Release, 2 cores): 251 CPU-s against 477. A change to one file recompiles its
# batch, so it is off by default for day-to-day work; scripts/test.sh (CI, cold caches) turns it
# on. Files with their own compile options (the per-ISA kernels, nn/kernels.cpp) are compiled
# alone by CMake either way, so the instruction-set isolation of nn/kernels.h is unchanged.
option(POSEMEND_UNITY "Compile the libraries as unity builds (faster cold builds)" OFF)
function(posemend_unity target)
  set_target_properties(${target} PROPERTIES UNITY_BUILD ${POSEMEND_UNITY} UNITY_BUILD_BATCH_SIZE 8)
endfunction()
