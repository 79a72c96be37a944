// What the CPU this process runs on can do, and which kernel path nn (and infer) use on it.
//
// One build runs on every x86-64 CPU: the hot kernels (fp32 GEMM, Adam, bias + activation, the
// half-precision weight products of infer/half_model) exist once per instruction set, each in
// its own translation unit compiled with that set's flags (nn/CMakeLists.txt), and are chosen
// once per process from cpuid, the state the OS saves (xgetbv) and POSEMEND_ISA:
//   portable  plain C++ / Eigen for the x86-64 baseline (SSE2), or whatever the target has;
//   avx2      AVX2 + FMA + F16C with the OS saving ymm state (Haswell and later, Zen);
//   avx512    AVX-512 F/BW/VL/DQ with the OS saving zmm and opmask state.
// POSEMEND_ISA=portable|avx2|avx512 caps the choice (a cap above what the CPU has is the CPU's
// best); any other non-empty value is an error (std::invalid_argument naming the variable and
// the values it takes). Non-x86 builds have the portable path only.
//
// AVX512-BF16 is used by the bf16 mixed-precision product (nn/precision.h), which the AVX-512
// table carries only when avx512_bf16 is set; the fp32 path never uses it. AMX-BF16 is detected
// and reported (benchmarks print it) but no kernel uses it yet. AMX tiles need the kernel's permission (Linux: arch_prctl(ARCH_REQ_XCOMP_PERM)),
// which detection requests; amx_bf16 is true only if it was granted.
#pragma once

#include <string>
#include <string_view>

namespace posemend::nn {

// Ordered: a higher value needs everything a lower one does.
enum class Isa { portable = 0, avx2 = 1, avx512 = 2 };

struct CpuFeatures {
  bool avx2_fma = false;     // AVX, AVX2, FMA, F16C, and the OS saves ymm state
  bool avx512 = false;       // AVX-512 F, BW, VL, DQ, and the OS saves zmm + opmask state
  bool avx512_bf16 = false;  // AVX512-BF16 (vdpbf16ps), with avx512
  bool avx512_vnni = false;  // AVX512-VNNI (vpdpbusd), with avx512
  bool avx_vnni = false;     // AVX-VNNI (vpdpbusd on ymm, VEX), with avx2_fma
  bool amx_bf16 = false;     // AMX-TILE + AMX-BF16, OS state enabled and permission granted
  std::string model;         // the CPU's brand string ("" if it has none)
};

// Detected on first call, then constant (thread-safe).
const CpuFeatures& cpu_features();

// The best path the features allow.
Isa best_isa(const CpuFeatures& features);

// Parses POSEMEND_ISA's value: "portable", "avx2" or "avx512". Throws std::invalid_argument
// "POSEMEND_ISA=VALUE: unknown instruction set; expected portable, avx2 or avx512" otherwise.
Isa parse_isa(std::string_view value);

// best, capped by the value of POSEMEND_ISA (cap: nullptr or "" for none; else parse_isa).
Isa resolve_isa(Isa best, const char* cap);

// The path in use: best_isa(cpu_features()), capped by POSEMEND_ISA if set and non-empty.
// Resolved on first call (then constant); throws what parse_isa throws, on every call, while
// the variable is invalid.
Isa active_isa();

const char* to_string(Isa isa);

// "AMD EPYC ...: avx2 avx512 avx512-bf16; path avx512" for benchmark and log headers.
std::string describe_cpu();

}  // namespace posemend::nn
