// cpuid / xgetbv detection and the POSEMEND_ISA cap (nn/cpu_features.h).
#include "nn/cpu_features.h"

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "core/enum_names.h"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#define POSEMEND_X86 1
#else
#define POSEMEND_X86 0
#endif
#if POSEMEND_X86 && defined(__linux__)
#include <sys/syscall.h>
#include <unistd.h>
#endif

namespace posemend::nn {

namespace {

// POSEMEND_ISA's values, in Isa's order (string literals: to_string returns their data()).
constexpr EnumNames<Isa, 3> kIsaNames{"instruction set", {"portable", "avx2", "avx512"}};

#if POSEMEND_X86
struct Regs {
  unsigned a = 0, b = 0, c = 0, d = 0;
};

Regs cpuid(unsigned leaf, unsigned sub) {
  Regs r;
  if (__get_cpuid_count(leaf, sub, &r.a, &r.b, &r.c, &r.d) == 0) return Regs{};
  return r;
}

bool bit(unsigned reg, int n) { return ((reg >> n) & 1u) != 0; }

// XCR0: which register state the OS saves on a context switch. xgetbv is only valid when
// cpuid says OSXSAVE (checked by the caller). Inline assembly: the _xgetbv intrinsic needs
// -mxsave, which this baseline file is not compiled with.
std::uint64_t xcr0() {
  unsigned lo = 0, hi = 0;
  __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
  return (static_cast<std::uint64_t>(hi) << 32) | lo;
}

// Linux gives a process AMX tile data only after it asks (ARCH_REQ_XCOMP_PERM for
// XFEATURE_XTILEDATA); without it the first tile instruction faults.
bool request_amx_permission() {
#if defined(__linux__)
  constexpr long kArchReqXcompPerm = 0x1023;
  constexpr long kXfeatureXtiledata = 18;
  return syscall(SYS_arch_prctl, kArchReqXcompPerm, kXfeatureXtiledata) == 0;
#else
  return false;
#endif
}

std::string brand_string() {
  if (cpuid(0x80000000u, 0).a < 0x80000004u) return "";
  char text[49] = {};
  for (unsigned i = 0; i < 3; ++i) {
    const Regs r = cpuid(0x80000002u + i, 0);
    const unsigned words[4] = {r.a, r.b, r.c, r.d};
    std::memcpy(text + 16 * i, words, 16);
  }
  std::string s(text);
  const auto first = s.find_first_not_of(' ');
  const auto last = s.find_last_not_of(' ');
  return first == std::string::npos ? "" : s.substr(first, last - first + 1);
}

CpuFeatures detect() {
  CpuFeatures f;
  f.model = brand_string();
  const unsigned max_leaf = cpuid(0, 0).a;
  const Regs l1 = cpuid(1, 0);
  if (!bit(l1.c, 27)) return f;  // no OSXSAVE: the OS saves no AVX state at all
  const std::uint64_t xcr = xcr0();
  const bool ymm_state = (xcr & 0x6u) == 0x6u;     // SSE + AVX
  const bool zmm_state = (xcr & 0xE6u) == 0xE6u;   // + opmask, ZMM_Hi256, Hi16_ZMM
  const bool tile_state = (xcr & 0x60000u) == 0x60000u;  // XTILECFG + XTILEDATA
  if (max_leaf < 7) return f;
  const Regs l7 = cpuid(7, 0);
  const Regs l7s1 = cpuid(7, 1);
  f.avx2_fma = ymm_state && bit(l1.c, 28) && bit(l1.c, 12) && bit(l1.c, 29) && bit(l7.b, 5);
  f.avx512 = f.avx2_fma && zmm_state && bit(l7.b, 16) && bit(l7.b, 17) && bit(l7.b, 30) && bit(l7.b, 31);
  f.avx512_bf16 = f.avx512 && bit(l7s1.a, 5);
  f.avx512_vnni = f.avx512 && bit(l7.c, 11);
  f.avx_vnni = f.avx2_fma && bit(l7s1.a, 4);
  if (tile_state && bit(l7.d, 24) && bit(l7.d, 22)) f.amx_bf16 = request_amx_permission();
  return f;
}
#else
CpuFeatures detect() { return {}; }
#endif

}  // namespace

const CpuFeatures& cpu_features() {
  static const CpuFeatures features = detect();
  return features;
}

Isa best_isa(const CpuFeatures& features) {
  if (features.avx512) return Isa::avx512;
  if (features.avx2_fma) return Isa::avx2;
  return Isa::portable;
}

Isa parse_isa(std::string_view value) {
  if (const auto isa = kIsaNames.find(value)) return *isa;
  throw std::invalid_argument("POSEMEND_ISA=" + std::string(value) + ": unknown instruction set; expected " + kIsaNames.alternatives());
}

Isa resolve_isa(Isa best, const char* cap) {
  if (cap == nullptr || *cap == '\0') return best;
  const Isa wanted = parse_isa(cap);
  return wanted < best ? wanted : best;
}

Isa active_isa() {
  // Resolved once; an invalid variable is reported on every call rather than ignored.
  struct Resolved {
    Isa isa = Isa::portable;
    std::string error;
  };
  static const Resolved resolved = [] {
    Resolved r;
    try {
      r.isa = resolve_isa(best_isa(cpu_features()), std::getenv("POSEMEND_ISA"));
    } catch (const std::invalid_argument& e) {
      r.error = e.what();
    }
    return r;
  }();
  if (!resolved.error.empty()) throw std::invalid_argument(resolved.error);
  return resolved.isa;
}

const char* to_string(Isa isa) { return kIsaNames.name(isa).data(); }

std::string describe_cpu() {
  const CpuFeatures& f = cpu_features();
  std::string s = f.model.empty() ? std::string("unknown CPU") : f.model;
  s += ":";
  if (f.avx2_fma) s += " avx2";
  if (f.avx512) s += " avx512";
  if (f.avx512_bf16) s += " avx512-bf16";
  if (f.avx512_vnni) s += " avx512-vnni";
  if (f.avx_vnni) s += " avx-vnni";
  if (f.amx_bf16) s += " amx-bf16";
  if (!f.avx2_fma) s += " baseline only";
  return s + "; path " + to_string(active_isa());
}

}  // namespace posemend::nn
