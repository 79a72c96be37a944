// The own AVX-512 fp32 GEMM (see nn/gemm_avx512.h for the contract and the design summary).
//
// One thread (gemm_serial):
//   for jc over n in steps of kNc            (packed op(B) block: kc x nc)
//     for pc over the K blocks               (K split into equal blocks of at most kMaxKc)
//       pack op(B)[pc, jc] into 14-column micro-panels
//       for ic over m in steps of kMc        (packed op(A) block: mc x kc, kept in L2)
//         pack op(A)[ic, pc] into 32-row micro-panels
//         for each 14-column panel jr:       (its kc x 14 floats stay in L1 across ir)
//           for each 32-row panel ir: 32 x 14 register tile over kc
// Several threads (gemm_threaded): per K block, the threads first pack, together, the block of
// the operand every strip needs into one shared buffer; then C is cut along its longer side into
// 64-row (or 28-column) strips taken from a shared counter, and a thread packs the strip's panels
// of the other operand and runs the same tiles.
// The tile's 28 accumulators live in zmm registers; per k it loads two A vectors, broadcasts
// 14 B values and issues 28 FMAs. Cache sizes here (Sapphire Rapids): 48 KiB L1d, 2 MiB L2 per
// core. kMaxKc = 384 puts one B micro-panel at <= 21 KiB (L1) and an A block of kMc x kc at
// <= 0.9 MiB (L2). (Measured on this machine: the 32 x 14 kernel alone runs at ~175 GFLOP/s
// against a ~207 GFLOP/s FMA peak; 48 x 8, 64 x 6, 32 x 12 tiles, a dup/pair-broadcast variant,
// embedded-broadcast FMAs, software prefetch, other kc/mc and reading op(A) = A in place without
// packing were all the same or slower.)
#include "nn/gemm_avx512.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <exception>
#include <new>
#include <thread>
#include <utility>
#include <vector>

#include <immintrin.h>

#include "nn/parallel.h"

namespace posemend::nn::detail {

namespace {

constexpr int kMr = 32;        // rows of a register tile (2 zmm)
constexpr int kNr = 14;        // columns of a register tile
constexpr Index kMaxKc = 384;  // inner-dimension block
constexpr Index kMc = 576;     // rows of a packed A block (multiple of kMr)
constexpr Index kNc = 2044;    // columns of a packed B block (multiple of kNr)

// A 64-byte aligned float buffer that only grows. One per thread per role (thread_local), so the
// steady state allocates nothing.
class PackBuffer {
 public:
  PackBuffer() = default;
  PackBuffer(const PackBuffer&) = delete;
  PackBuffer& operator=(const PackBuffer&) = delete;
  ~PackBuffer() { std::free(data_); }
  float* get(Index floats) {
    if (floats > capacity_) {
      std::free(data_);
      data_ = nullptr;
      capacity_ = 0;
      const auto bytes = static_cast<std::size_t>((floats * 4 + 63) / 64 * 64);
      data_ = static_cast<float*>(std::aligned_alloc(64, bytes));
      if (data_ == nullptr) throw std::bad_alloc();
      capacity_ = floats;
    }
    return data_;
  }

 private:
  float* data_ = nullptr;
  Index capacity_ = 0;
};

thread_local PackBuffer tl_pack_a;
thread_local PackBuffer tl_pack_b;

__mmask16 lanes(Index n) {  // mask of the first n (0..16) lanes
  return n >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << n) - 1u);
}

// ---------------------------------------------------------------------------------------------
// Micro-kernel: C[0:rows, 0:NC] (column stride ldc) = alpha * Ap * Bp + beta * C (beta == 0: C
// not read). Ap: kc steps of MV*16 floats (aligned), Bp: kc steps of kNr floats. The last row
// vector is masked with `last` (rows beyond it are neither read nor written).
template <int MV, int NC>
void micro_kernel(Index kc, const float* __restrict ap, const float* __restrict bp, float* __restrict c, Index ldc,
                  __mmask16 last, float alpha, float beta) {
  __m512 acc[MV][NC];
#pragma GCC unroll 16
  for (int j = 0; j < NC; ++j) {
#pragma GCC unroll 2
    for (int i = 0; i < MV; ++i) acc[i][j] = _mm512_setzero_ps();
  }
  // Unrolled by two: measured ~4% faster than a plain loop on this machine's 32 x 14 tile (less
  // loop overhead between the FMA chains; GCC does not unroll it by itself).
#pragma GCC unroll 2
  for (Index k = 0; k < kc; ++k) {
    __m512 av[MV];
#pragma GCC unroll 2
    for (int i = 0; i < MV; ++i) av[i] = _mm512_load_ps(ap + 16 * i);
#pragma GCC unroll 16
    for (int j = 0; j < NC; ++j) {
      const __m512 bv = _mm512_set1_ps(bp[j]);
#pragma GCC unroll 2
      for (int i = 0; i < MV; ++i) acc[i][j] = _mm512_fmadd_ps(av[i], bv, acc[i][j]);
    }
    ap += 16 * MV;
    bp += kNr;
  }
  const __m512 va = _mm512_set1_ps(alpha);
  const __m512 vb = _mm512_set1_ps(beta);
#pragma GCC unroll 16
  for (int j = 0; j < NC; ++j) {
    float* cj = c + j * ldc;
#pragma GCC unroll 2
    for (int i = 0; i < MV; ++i) {
      const __mmask16 mask = i == MV - 1 ? last : static_cast<__mmask16>(0xFFFF);
      __m512 v = _mm512_mul_ps(acc[i][j], va);
      if (beta != 0.0f) v = _mm512_fmadd_ps(vb, _mm512_maskz_loadu_ps(mask, cj + 16 * i), v);
      _mm512_mask_storeu_ps(cj + 16 * i, mask, v);
    }
  }
}

using KernelFn = void (*)(Index, const float*, const float*, float*, Index, __mmask16, float, float);

template <int MV, std::size_t... J>
constexpr auto kernel_row(std::index_sequence<J...>) {
  return std::array<KernelFn, sizeof...(J)>{&micro_kernel<MV, static_cast<int>(J) + 1>...};
}

// kKernels[MV - 1][NC - 1]
const std::array<KernelFn, kNr> kKernels[2] = {kernel_row<1>(std::make_index_sequence<kNr>{}),
                                               kernel_row<2>(std::make_index_sequence<kNr>{})};

// ---------------------------------------------------------------------------------------------
// Packing

// In-register transpose of 16 vectors: r[i][j] becomes r[j][i].
// GCC 12's unpack/shuffle intrinsics pass `_mm512_undefined_ps()` (defined as `__m512 __Y = __Y`)
// as their unused merge source, which -W(maybe-)uninitialized reports at every call site: a false
// positive.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
void transpose16(__m512 r[16]) {
  __m512 t[16];
  for (int i = 0; i < 16; i += 2) {
    t[i] = _mm512_unpacklo_ps(r[i], r[i + 1]);
    t[i + 1] = _mm512_unpackhi_ps(r[i], r[i + 1]);
  }
  for (int i = 0; i < 16; i += 4) {
    r[i] = _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(t[i]), _mm512_castps_pd(t[i + 2])));
    r[i + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(t[i]), _mm512_castps_pd(t[i + 2])));
    r[i + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(_mm512_castps_pd(t[i + 1]), _mm512_castps_pd(t[i + 3])));
    r[i + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(_mm512_castps_pd(t[i + 1]), _mm512_castps_pd(t[i + 3])));
  }
  // Now r[4q + s] holds, in each 128-bit lane L, elements s of rows 4q..4q+3 of lane L.
  for (int s = 0; s < 4; ++s) {
    t[s] = _mm512_shuffle_f32x4(r[s], r[4 + s], 0x88);       // lanes 0,2 of r[s], lanes 0,2 of r[4+s]
    t[4 + s] = _mm512_shuffle_f32x4(r[s], r[4 + s], 0xDD);   // lanes 1,3
    t[8 + s] = _mm512_shuffle_f32x4(r[8 + s], r[12 + s], 0x88);
    t[12 + s] = _mm512_shuffle_f32x4(r[8 + s], r[12 + s], 0xDD);
  }
  for (int s = 0; s < 4; ++s) {
    r[s] = _mm512_shuffle_f32x4(t[s], t[8 + s], 0x88);
    r[4 + s] = _mm512_shuffle_f32x4(t[4 + s], t[12 + s], 0x88);
    r[8 + s] = _mm512_shuffle_f32x4(t[s], t[8 + s], 0xDD);
    r[12 + s] = _mm512_shuffle_f32x4(t[4 + s], t[12 + s], 0xDD);
  }
}
#pragma GCC diagnostic pop

// out[k * out_stride + c] = src[k + c * ld] for k < kc, c < cols (<= 16); lanes c >= cols are
// written as zeros when store_mask covers them.
void pack_transposed(const float* src, Index ld, Index kc, Index cols, float* out, Index out_stride,
                     __mmask16 store_mask) {
  __m512 r[16];
  for (Index kb = 0; kb < kc; kb += 16) {
    const Index kn = std::min<Index>(16, kc - kb);
    const __mmask16 km = lanes(kn);
    for (Index c = 0; c < 16; ++c) {
      r[c] = c < cols ? _mm512_maskz_loadu_ps(km, src + c * ld + kb) : _mm512_setzero_ps();
    }
    transpose16(r);
    for (Index kk = 0; kk < kn; ++kk) _mm512_mask_storeu_ps(out + (kb + kk) * out_stride, store_mask, r[kk]);
  }
}

// One A micro-panel: rows [i0, i0 + rows) of op(A) (rows <= 32), k in [k0, k0 + kc). Layout:
// kc steps of s floats, s = 32 if rows > 16 else 16, rows beyond `rows` zero.
void pack_a_panel(bool ta, const float* a, Index lda, Index i0, Index rows, Index k0, Index kc, float* out) {
  const Index s = rows > 16 ? 32 : 16;
  if (!ta) {  // op(A)(i, k) = a[i + k * lda]: 32 contiguous floats per k
    const float* src = a + i0 + k0 * lda;
    const __mmask16 m0 = lanes(rows);
    if (s == 32) {
      const __mmask16 m1 = lanes(rows - 16);
      for (Index k = 0; k < kc; ++k) {
        const float* col = src + k * lda;
        _mm512_store_ps(out + k * 32, _mm512_maskz_loadu_ps(m0, col));
        _mm512_store_ps(out + k * 32 + 16, _mm512_maskz_loadu_ps(m1, col + 16));
      }
    } else {
      for (Index k = 0; k < kc; ++k) _mm512_store_ps(out + k * 16, _mm512_maskz_loadu_ps(m0, src + k * lda));
    }
  } else {  // op(A)(i, k) = a[k + i * lda]: transpose 16 x 16 blocks
    const float* src = a + k0 + i0 * lda;
    for (Index ib = 0; ib < s; ib += 16) {
      pack_transposed(src + ib * lda, lda, kc, std::max<Index>(0, std::min<Index>(16, rows - ib)), out + ib, s,
                      static_cast<__mmask16>(0xFFFF));
    }
  }
}

// One B micro-panel: columns [j0, j0 + cols) of op(B) (cols <= 14), k in [k0, k0 + kc). Layout:
// kc steps of kNr floats (entries beyond cols unspecified; the kernel for `cols` never reads them).
void pack_b_panel(bool tb, const float* b, Index ldb, Index j0, Index cols, Index k0, Index kc, float* out) {
  const __mmask16 m = lanes(cols);
  if (tb) {  // op(B)(k, j) = b[j + k * ldb]: cols contiguous floats per k
    const float* src = b + j0 + k0 * ldb;
    for (Index k = 0; k < kc; ++k) _mm512_mask_storeu_ps(out + k * kNr, m, _mm512_maskz_loadu_ps(m, src + k * ldb));
  } else {  // op(B)(k, j) = b[k + j * ldb]
    pack_transposed(b + k0 + j0 * ldb, ldb, kc, cols, out, kNr, m);
  }
}

// ---------------------------------------------------------------------------------------------

struct Problem {
  bool ta, tb;
  Index m, n, k;
  float alpha;
  const float* a;
  Index lda;
  const float* b;
  Index ldb;
  float beta;
  float* c;
  Index ldc;
};

Index ceil_div(Index a, Index b) { return (a + b - 1) / b; }
Index round_up(Index a, Index b) { return ceil_div(a, b) * b; }

// The K blocking: a function of k alone (so of neither the thread count nor the C range).
Index k_block(Index k) { return ceil_div(k, ceil_div(k, kMaxKc)); }

// Packs rows [m0, m1) of op(A) for one K block into 32-row panels at ap + (i - m0) * kc.
void pack_a_rows(const Problem& p, Index m0, Index m1, Index k0, Index kc, float* ap) {
  for (Index ir = 0; ir < m1 - m0; ir += kMr) {
    pack_a_panel(p.ta, p.a, p.lda, m0 + ir, std::min<Index>(kMr, m1 - m0 - ir), k0, kc, ap + ir * kc);
  }
}

// Packs columns [n0, n1) of op(B) for one K block into 14-column panels at bp + (j - n0) * kc.
void pack_b_cols(const Problem& p, Index n0, Index n1, Index k0, Index kc, float* bp) {
  for (Index jr = 0; jr < n1 - n0; jr += kNr) {
    pack_b_panel(p.tb, p.b, p.ldb, n0 + jr, std::min<Index>(kNr, n1 - n0 - jr), k0, kc, bp + jr * kc);
  }
}

// C[m0:m1, n0:n1] (+)= the product over one K block of depth kc, from packed panels (ap for rows
// m0.., bp for columns n0..). beta: the factor of C's previous content (p.beta for the first
// block, 1 for the others).
void compute_block(const Problem& p, Index kc, float beta, const float* ap, Index m0, Index m1, const float* bp,
                   Index n0, Index n1) {
  for (Index jr = 0; jr < n1 - n0; jr += kNr) {
    const Index cols = std::min<Index>(kNr, n1 - n0 - jr);
    const float* bpanel = bp + jr * kc;
    float* cblock = p.c + m0 + (n0 + jr) * p.ldc;
    for (Index ir = 0; ir < m1 - m0; ir += kMr) {
      const Index rows = std::min<Index>(kMr, m1 - m0 - ir);
      const int mv = rows > 16 ? 2 : 1;
      kKernels[mv - 1][static_cast<std::size_t>(cols - 1)](kc, ap + ir * kc, bpanel, cblock + ir, p.ldc,
                                                           lanes(rows - 16 * (mv - 1)), p.alpha, beta);
    }
  }
}

// The whole product on the calling thread: B blocks of kc x kNc, A blocks of kMc x kc.
void gemm_serial(const Problem& p) {
  const Index kcb = k_block(p.k);
  float* const bp = tl_pack_b.get(std::min(kNc, round_up(p.n, kNr)) * kcb);
  float* const ap = tl_pack_a.get(std::min(kMc, round_up(p.m, kMr)) * kcb);
  for (Index jc = 0; jc < p.n; jc += kNc) {
    const Index jc1 = std::min(p.n, jc + kNc);
    for (Index k0 = 0; k0 < p.k; k0 += kcb) {
      const Index kc = std::min(kcb, p.k - k0);
      const float beta = k0 == 0 ? p.beta : 1.0f;
      pack_b_cols(p, jc, jc1, k0, kc, bp);
      for (Index ic = 0; ic < p.m; ic += kMc) {
        const Index ic1 = std::min(p.m, ic + kMc);
        pack_a_rows(p, ic, ic1, k0, kc, ap);
        compute_block(p, kc, beta, ap, ic, ic1, bp, jc, jc1);
      }
    }
  }
}

// Work units of the threaded product: 64-row strips of C (split_rows) or 28-column strips.
constexpr Index kRowUnit = 2 * kMr;
constexpr Index kColUnit = 2 * kNr;

// The product on `threads` threads (run_team, nn/parallel.h), one K block after another (the K
// blocking is k_block's, as in gemm_serial), each in two phases of claimed work:
// 1. The block of the operand every strip needs (all of op(B) for row strips, all of op(A) for
//    column strips) is packed once into one shared buffer; its panels are units taken from a
//    counter, and a thread that runs out of them waits until the ones others took are done.
// 2. C is cut along its longer side into 64-row (or 28-column) strips, also taken from a
//    counter; a thread packs the strip's panels of the other operand into its own buffer and
//    runs the tiles for this K block. A thread that runs out of strips waits until all are done,
//    since the next block repacks the shared buffer and adds to the same strips.
// Keeping one K block of the shared operand (at most kMaxKc x 1,000 floats here) in both cores'
// L2 while all strips pass is what makes this ~10% faster on two threads than strips that each
// ran through every K block (and streamed the whole operand from L3 per strip). The waits are
// short (a unit is a few microseconds). A thread that joins late finds the units of the blocks
// already done taken and moves on; the caller alone does it all if need be. Who packs a panel or
// computes a strip changes no bits, and every element still sums its K blocks in order.
void gemm_threaded(const Problem& p, bool split_rows, Index units, int threads) {
  const Index kcb = k_block(p.k);
  const Index width = split_rows ? round_up(p.n, kNr) : round_up(p.m, kMr);
  float* const whole = (split_rows ? tl_pack_b : tl_pack_a).get(kcb * width);  // the caller's; one K block
  const Index panel = split_rows ? kNr : kMr;
  const Index extent = split_rows ? p.n : p.m;
  constexpr Index kPanelsPerUnit = 4;
  const Index pack_units = ceil_div(ceil_div(extent, panel), kPanelsPerUnit);
  const Index k_blocks = ceil_div(p.k, kcb);
  // Per K block: next pack unit, packed units, next strip, finished strips.
  struct BlockCounters {
    std::atomic<Index> next_pack{0}, packed{0}, next_strip{0}, finished{0};
  };
  std::vector<BlockCounters> counters(static_cast<std::size_t>(k_blocks));
  auto wait_until = [](const std::atomic<Index>& count, Index target) {
    for (unsigned spin = 0; count.load(std::memory_order_acquire) < target; ++spin) {
      if (spin < 4096) {
        _mm_pause();
      } else {
        std::this_thread::yield();
      }
    }
  };
  run_team(threads, [&] {
    float* strip = nullptr;
    for (Index kb = 0; kb < k_blocks; ++kb) {
      BlockCounters& c = counters[static_cast<std::size_t>(kb)];
      const Index k0 = kb * kcb;
      const Index kc = std::min(kcb, p.k - k0);
      const float beta = kb == 0 ? p.beta : 1.0f;
      for (Index u = c.next_pack.fetch_add(1, std::memory_order_relaxed); u < pack_units;
           u = c.next_pack.fetch_add(1, std::memory_order_relaxed)) {
        const Index e0 = u * kPanelsPerUnit * panel;
        const Index e1 = std::min(extent, e0 + kPanelsPerUnit * panel);
        if (split_rows) {
          pack_b_cols(p, e0, e1, k0, kc, whole + e0 * kc);
        } else {
          pack_a_rows(p, e0, e1, k0, kc, whole + e0 * kc);
        }
        c.packed.fetch_add(1, std::memory_order_release);
      }
      wait_until(c.packed, pack_units);
      for (Index u = c.next_strip.fetch_add(1, std::memory_order_relaxed); u < units;
           u = c.next_strip.fetch_add(1, std::memory_order_relaxed)) {
        if (strip == nullptr) strip = split_rows ? tl_pack_a.get(kRowUnit * kcb) : tl_pack_b.get(kColUnit * kcb);
        if (split_rows) {
          const Index r0 = u * kRowUnit, r1 = std::min(p.m, r0 + kRowUnit);
          pack_a_rows(p, r0, r1, k0, kc, strip);
          compute_block(p, kc, beta, strip, r0, r1, whole, 0, p.n);
        } else {
          const Index c0 = u * kColUnit, c1 = std::min(p.n, c0 + kColUnit);
          pack_b_cols(p, c0, c1, k0, kc, strip);
          compute_block(p, kc, beta, whole, 0, p.m, strip, c0, c1);
        }
        c.finished.fetch_add(1, std::memory_order_release);
      }
      wait_until(c.finished, units);
    }
  });
}

// C = beta * C (the k == 0 product); beta == 0 writes zeros without reading C.
void scale_c(const Problem& p) {
  for (Index j = 0; j < p.n; ++j) {
    float* cj = p.c + j * p.ldc;
    for (Index i = 0; i < p.m; ++i) cj[i] = p.beta == 0.0f ? 0.0f : p.beta * cj[i];
  }
}

}  // namespace

void gemm_own(bool transpose_a, bool transpose_b, Index m, Index n, Index k, float alpha, const float* a, Index lda,
              const float* b, Index ldb, float beta, float* c, Index ldc, int threads) {
  const Problem p{transpose_a, transpose_b, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc};
  if (m <= 0 || n <= 0) return;
  if (k <= 0) {
    scale_c(p);
    return;
  }
  // Threads take strips of C along its larger side: each packs all of the smaller operand and
  // strips of the larger one, so the duplicated packing is the cheaper one.
  const bool split_rows = m >= n;
  const Index units = split_rows ? ceil_div(m, kRowUnit) : ceil_div(n, kColUnit);
  const double macs = static_cast<double>(m) * static_cast<double>(n) * static_cast<double>(k);
  // No std::min<double> here: an out-of-line copy of that inline template compiled with this
  // file's AVX-512 flags could be the one the linker keeps for the portable code too.
  int nt = threads > 1 ? threads : 1;
  const double by_work = std::floor(macs / 1.0e6) + 1.0;  // >= ~1M MACs per thread
  if (by_work < static_cast<double>(nt)) nt = static_cast<int>(by_work);
  nt = static_cast<int>(std::min<Index>(nt, units));
  nt = std::min(nt, available_threads());
  if (nt <= 1) {
    gemm_serial(p);
  } else {
    gemm_threaded(p, split_rows, units, nt);
  }
}

}  // namespace posemend::nn::detail
