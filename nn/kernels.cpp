// The portable path's kernels (this file is compiled with the build's baseline flags) and the
// choice of table (nn/kernels.h).
#include "nn/kernels.h"

#include <Eigen/Core>

#include <atomic>
#include <cmath>
#include <string>

#include "nn/tensor.h"

namespace posemend::nn::detail {

namespace portable {
#include "nn/eigen_product.inc"
#include "nn/elementwise.inc"
}  // namespace portable

namespace {

const Kernels kPortable{Isa::portable,       &portable::gemm_eigen, nullptr, nullptr, &portable::adam,
                        &portable::bias_act, &portable::act_grad,   nullptr, nullptr, nullptr};

std::atomic<const Kernels*> g_forced{nullptr};

const Kernels& active_kernels() {
  static const Kernels* const active = kernels_for(active_isa());
  return *active;
}

}  // namespace

const Kernels* kernels_for(Isa isa) {
  if (isa == Isa::portable) return &kPortable;
#ifdef POSEMEND_X86_KERNELS
  const CpuFeatures& f = cpu_features();
  if (isa == Isa::avx2 && f.avx2_fma) return &kernels_avx2();
  if (isa == Isa::avx512 && f.avx512) return &kernels_avx512();
#endif
  return nullptr;
}

W8a8Fn w8a8_kernel(W8a8Kernel which) {
#ifdef POSEMEND_X86_KERNELS
  const CpuFeatures& f = cpu_features();
  switch (which) {
    case W8a8Kernel::avx2:
      return f.avx2_fma ? &w8a8_gemv_avx2 : nullptr;
    case W8a8Kernel::avx_vnni:
      return f.avx_vnni ? &w8a8_gemv_avxvnni : nullptr;
    case W8a8Kernel::avx512_vnni:
      return f.avx512_vnni ? &w8a8_gemv_avx512vnni : nullptr;
  }
#else
  (void)which;
#endif
  return nullptr;
}

const Kernels& kernels() {
  const Kernels* forced = g_forced.load(std::memory_order_acquire);
  return forced != nullptr ? *forced : active_kernels();
}

ScopedIsa::ScopedIsa(Isa isa) : previous_(g_forced.load(std::memory_order_acquire)) {
  const Kernels* k = kernels_for(isa);
  POSEMEND_CHECK(k != nullptr, std::string("ScopedIsa: this CPU or build has no ") + to_string(isa) + " path");
  g_forced.store(k, std::memory_order_release);
}

ScopedIsa::~ScopedIsa() { g_forced.store(previous_, std::memory_order_release); }

}  // namespace posemend::nn::detail
