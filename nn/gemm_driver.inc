// The blocking and threading of the own GEMMs (nn/gemm_avx512.h), shared by the fp32 kernel
// (nn/gemm_avx512.cpp) and the bf16 one (nn/gemm_avx512bf16.cpp). Each of those files includes
// this inside its own anonymous namespace, so every function and instantiation here is that
// file's alone, compiled with its instruction set (no Eigen, no shared inline code: see
// scripts/check_isa_objects.sh). Needs <algorithm>, <array>, <atomic>, <cmath>, <cstdlib>,
// <new>, <thread>, <utility>, <vector>, <immintrin.h> and nn/parallel.h before it.
//
// One thread (gemm_serial):
//   for jc over n in steps of kNc            (packed op(B) block)
//     for pc over the K blocks               (K split into equal blocks of at most K::kMaxKc)
//       pack op(B)[pc, jc] into 14-column micro-panels
//       for ic over m in steps of kMc        (packed op(A) block, kept in L2)
//         pack op(A)[ic, pc] into 32-row micro-panels
//         for each 14-column panel jr:       (stays in L1 across ir)
//           for each 32-row panel ir: 32 x 14 register tile over the block
// Several threads (gemm_threaded): per K block, the threads first pack, together, the block of
// the operand every strip needs into one shared buffer; then C is cut along its longer side into
// 64-row (or 28-column) strips taken from a shared counter, and a thread packs the strip's panels
// of the other operand and runs the same tiles.
//
// A kernel K (a struct of static members) gives the element type of the packed panels and how
// they are made and multiplied:
//   using Elem;                        4 bytes: a float, or two bf16 in a uint32
//   static constexpr Index kMaxKc;     largest inner-dimension block
//   static constexpr Index kKGrain;    K blocks are multiples of this (but the last)
//   static Index depth(Index kc);      Elems per panel row (A) or column (B) for kc inner steps
//   static void pack_a_panel(bool ta, const float* a, Index lda, Index i0, Index rows, Index k0,
//                            Index kc, Elem* out);
//       rows [i0, i0 + rows) (<= 32) of op(A), k in [k0, k0 + kc): depth(kc) steps of s Elems,
//       s = 32 if rows > 16 else 16, 64-byte aligned steps, rows beyond `rows` zero;
//   static void pack_b_panel(bool tb, const float* b, Index ldb, Index j0, Index cols, Index k0,
//                            Index kc, Elem* out);
//       columns [j0, j0 + cols) (<= 14) of op(B): depth(kc) steps of kNr Elems (entries beyond
//       cols unspecified);
//   using AVec; static AVec load_a(const Elem* p);   16 lanes of a packed A step (aligned)
//   using BVec; static BVec broadcast_b(Elem e);     one B entry in every lane
//   static __m512 madd(__m512 acc, AVec a, BVec b);  acc + a * b for the step (fp32 lanes)
// and tile<K, MV, NC> (below) multiplies the panels with them.

constexpr int kMr = 32;      // rows of a register tile (2 zmm)
constexpr int kNr = 14;      // columns of a register tile
constexpr Index kMc = 576;   // rows of a packed A block (multiple of kMr)
constexpr Index kNc = 2044;  // columns of a packed B block (multiple of kNr)

// A 64-byte aligned buffer that only grows. One per thread per role (thread_local), so the
// steady state allocates nothing.
template <class E>
class PackBuffer {
 public:
  PackBuffer() = default;
  PackBuffer(const PackBuffer&) = delete;
  PackBuffer& operator=(const PackBuffer&) = delete;
  ~PackBuffer() { release(); }
  E* get(Index elems) {
    if (elems > capacity_) {
      release();
      // Aligned operator new (C++17), not std::aligned_alloc, which Windows' C runtime lacks.
      const auto bytes = static_cast<std::size_t>((elems * static_cast<Index>(sizeof(E)) + 63) / 64 * 64);
      data_ = static_cast<E*>(::operator new(bytes, kAlignment));
      capacity_ = elems;
    }
    return data_;
  }

 private:
  static constexpr std::align_val_t kAlignment{64};
  void release() {
    if (data_ != nullptr) ::operator delete(data_, kAlignment);
    data_ = nullptr;
    capacity_ = 0;
  }
  E* data_ = nullptr;
  Index capacity_ = 0;
};

template <class K>
PackBuffer<typename K::Elem>& pack_a_buffer() {
  static thread_local PackBuffer<typename K::Elem> buffer;
  return buffer;
}
template <class K>
PackBuffer<typename K::Elem>& pack_b_buffer() {
  static thread_local PackBuffer<typename K::Elem> buffer;
  return buffer;
}

__mmask16 lanes(Index n) {  // mask of the first n (0..16) lanes; n <= 0: none
  return n >= 16 ? static_cast<__mmask16>(0xFFFF) : n <= 0 ? static_cast<__mmask16>(0) : static_cast<__mmask16>((1u << n) - 1u);
}

// The end of a tile: C[:, j] = alpha * acc[., j] + beta * C[:, j] (beta == 0: C not read), the
// last row vector masked with `last`.
template <int MV, int NC>
void store_tile(const __m512 (&acc)[MV][NC], float* __restrict c, Index ldc, __mmask16 last, float alpha, float beta) {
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

// Micro-kernel: C[0:rows, 0:NC] (column stride ldc) = alpha * Ap * Bp + beta * C (beta == 0: C
// not read) over `steps` packed steps. Ap: steps of MV * 16 Elems (aligned), Bp: steps of kNr
// Elems. The last row vector is masked with `last` (rows beyond it are neither read nor written).
// The 28 accumulators of the 32 x 14 tile live in zmm registers; per step it loads two A vectors,
// broadcasts 14 B entries and issues 28 multiply-adds.
template <class K, int MV, int NC>
void tile(Index steps, const typename K::Elem* __restrict ap, const typename K::Elem* __restrict bp,
          float* __restrict c, Index ldc, __mmask16 last, float alpha, float beta) {
  __m512 acc[MV][NC];
#pragma GCC unroll 16
  for (int j = 0; j < NC; ++j) {
#pragma GCC unroll 2
    for (int i = 0; i < MV; ++i) acc[i][j] = _mm512_setzero_ps();
  }
  // Unrolled by two: measured ~4% faster than a plain loop on the fp32 32 x 14 tile (less loop
  // overhead between the FMA chains; GCC does not unroll it by itself).
#pragma GCC unroll 2
  for (Index s = 0; s < steps; ++s) {
    typename K::AVec av[MV];
#pragma GCC unroll 2
    for (int i = 0; i < MV; ++i) av[i] = K::load_a(ap + 16 * i);
#pragma GCC unroll 16
    for (int j = 0; j < NC; ++j) {
      const typename K::BVec bv = K::broadcast_b(bp[j]);
#pragma GCC unroll 2
      for (int i = 0; i < MV; ++i) acc[i][j] = K::madd(acc[i][j], av[i], bv);
    }
    ap += 16 * MV;
    bp += kNr;
  }
  store_tile<MV, NC>(acc, c, ldc, last, alpha, beta);
}

template <class K>
using TileFn = void (*)(Index, const typename K::Elem*, const typename K::Elem*, float*, Index, __mmask16, float,
                        float);

template <class K, int MV, std::size_t... J>
constexpr std::array<TileFn<K>, sizeof...(J)> tile_row(std::index_sequence<J...>) {
  return {&tile<K, MV, static_cast<int>(J) + 1>...};
}

// kTiles<K>[MV - 1][NC - 1]: the tile for MV row vectors (1 or 2) and NC (1..kNr) columns.
template <class K>
constexpr std::array<TileFn<K>, kNr> kTiles[2] = {tile_row<K, 1>(std::make_index_sequence<kNr>{}),
                                                  tile_row<K, 2>(std::make_index_sequence<kNr>{})};

// In-register transpose of 16 vectors of 32-bit lanes: r[i][j] becomes r[j][i].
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

// The K blocking: a function of k alone (so of neither the thread count nor the C range);
// nn/gemm_avx512.h gemm_k_block.
template <class K>
Index k_block(Index k) {
  return gemm_k_block(k, K::kMaxKc, K::kKGrain);
}

// Packs rows [m0, m1) of op(A) for one K block into 32-row panels at ap + (i - m0) * depth(kc).
template <class K>
void pack_a_rows(const Problem& p, Index m0, Index m1, Index k0, Index kc, typename K::Elem* ap) {
  const Index d = K::depth(kc);
  for (Index ir = 0; ir < m1 - m0; ir += kMr) {
    K::pack_a_panel(p.ta, p.a, p.lda, m0 + ir, std::min<Index>(kMr, m1 - m0 - ir), k0, kc, ap + ir * d);
  }
}

// Packs columns [n0, n1) of op(B) for one K block into 14-column panels at bp + (j - n0) * depth(kc).
template <class K>
void pack_b_cols(const Problem& p, Index n0, Index n1, Index k0, Index kc, typename K::Elem* bp) {
  const Index d = K::depth(kc);
  for (Index jr = 0; jr < n1 - n0; jr += kNr) {
    K::pack_b_panel(p.tb, p.b, p.ldb, n0 + jr, std::min<Index>(kNr, n1 - n0 - jr), k0, kc, bp + jr * d);
  }
}

// C[m0:m1, n0:n1] (+)= the product over one K block of depth kc, from packed panels (ap for rows
// m0.., bp for columns n0..). beta: the factor of C's previous content (p.beta for the first
// block, 1 for the others).
template <class K>
void compute_block(const Problem& p, Index kc, float beta, const typename K::Elem* ap, Index m0, Index m1,
                   const typename K::Elem* bp, Index n0, Index n1) {
  const Index d = K::depth(kc);
  for (Index jr = 0; jr < n1 - n0; jr += kNr) {
    const Index cols = std::min<Index>(kNr, n1 - n0 - jr);
    const typename K::Elem* bpanel = bp + jr * d;
    float* cblock = p.c + m0 + (n0 + jr) * p.ldc;
    for (Index ir = 0; ir < m1 - m0; ir += kMr) {
      const Index rows = std::min<Index>(kMr, m1 - m0 - ir);
      const int mv = rows > 16 ? 2 : 1;
      kTiles<K>[mv - 1][static_cast<std::size_t>(cols - 1)](d, ap + ir * d, bpanel, cblock + ir, p.ldc, lanes(rows - 16 * (mv - 1)), p.alpha, beta);
    }
  }
}

// The whole product on the calling thread: B blocks of kc x kNc, A blocks of kMc x kc.
template <class K>
void gemm_serial(const Problem& p) {
  const Index kcb = k_block<K>(p.k);
  typename K::Elem* const bp = pack_b_buffer<K>().get(std::min(kNc, round_up(p.n, kNr)) * K::depth(kcb));
  typename K::Elem* const ap = pack_a_buffer<K>().get(std::min(kMc, round_up(p.m, kMr)) * K::depth(kcb));
  for (Index jc = 0; jc < p.n; jc += kNc) {
    const Index jc1 = std::min(p.n, jc + kNc);
    for (Index k0 = 0; k0 < p.k; k0 += kcb) {
      const Index kc = std::min(kcb, p.k - k0);
      const float beta = k0 == 0 ? p.beta : 1.0f;
      pack_b_cols<K>(p, jc, jc1, k0, kc, bp);
      for (Index ic = 0; ic < p.m; ic += kMc) {
        const Index ic1 = std::min(p.m, ic + kMc);
        pack_a_rows<K>(p, ic, ic1, k0, kc, ap);
        compute_block<K>(p, kc, beta, ap, ic, ic1, bp, jc, jc1);
      }
    }
  }
}

// Work units of the threaded product: 64-row strips of C (split_rows) or 28-column strips.
constexpr Index kRowUnit = 2 * kMr;
constexpr Index kColUnit = 2 * kNr;

void wait_until(const std::atomic<Index>& count, Index target) {
  for (unsigned spin = 0; count.load(std::memory_order_acquire) < target; ++spin) {
    if (spin < 4096) {
      _mm_pause();
    } else {
      std::this_thread::yield();
    }
  }
}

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
template <class K>
void gemm_threaded(const Problem& p, bool split_rows, Index units, int threads) {
  using Elem = typename K::Elem;
  const Index kcb = k_block<K>(p.k);
  const Index width = split_rows ? round_up(p.n, kNr) : round_up(p.m, kMr);
  Elem* const whole = (split_rows ? pack_b_buffer<K>() : pack_a_buffer<K>()).get(K::depth(kcb) * width);  // the caller's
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
  run_team(threads, [&] {
    Elem* strip = nullptr;
    for (Index kb = 0; kb < k_blocks; ++kb) {
      BlockCounters& c = counters[static_cast<std::size_t>(kb)];
      const Index k0 = kb * kcb;
      const Index kc = std::min(kcb, p.k - k0);
      const Index d = K::depth(kc);
      const float beta = kb == 0 ? p.beta : 1.0f;
      for (Index u = c.next_pack.fetch_add(1, std::memory_order_relaxed); u < pack_units;
           u = c.next_pack.fetch_add(1, std::memory_order_relaxed)) {
        const Index e0 = u * kPanelsPerUnit * panel;
        const Index e1 = std::min(extent, e0 + kPanelsPerUnit * panel);
        if (split_rows) {
          pack_b_cols<K>(p, e0, e1, k0, kc, whole + e0 * d);
        } else {
          pack_a_rows<K>(p, e0, e1, k0, kc, whole + e0 * d);
        }
        c.packed.fetch_add(1, std::memory_order_release);
      }
      wait_until(c.packed, pack_units);
      for (Index u = c.next_strip.fetch_add(1, std::memory_order_relaxed); u < units;
           u = c.next_strip.fetch_add(1, std::memory_order_relaxed)) {
        if (strip == nullptr) {
          strip = split_rows ? pack_a_buffer<K>().get(kRowUnit * K::depth(kcb))
                             : pack_b_buffer<K>().get(kColUnit * K::depth(kcb));
        }
        if (split_rows) {
          const Index r0 = u * kRowUnit, r1 = std::min(p.m, r0 + kRowUnit);
          pack_a_rows<K>(p, r0, r1, k0, kc, strip);
          compute_block<K>(p, kc, beta, strip, r0, r1, whole, 0, p.n);
        } else {
          const Index c0 = u * kColUnit, c1 = std::min(p.n, c0 + kColUnit);
          pack_b_cols<K>(p, c0, c1, k0, kc, strip);
          compute_block<K>(p, kc, beta, whole, 0, p.m, strip, c0, c1);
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

// The contract of gemm_own (nn/gemm_avx512.h) for kernel K.
template <class K>
void gemm_run(const Problem& p, int threads) {
  if (p.m <= 0 || p.n <= 0) return;
  if (p.k <= 0) {
    scale_c(p);
    return;
  }
  // Threads take strips of C along its larger side: each packs all of the smaller operand and
  // strips of the larger one, so the duplicated packing is the cheaper one.
  const bool split_rows = p.m >= p.n;
  const Index units = split_rows ? ceil_div(p.m, kRowUnit) : ceil_div(p.n, kColUnit);
  const double macs = static_cast<double>(p.m) * static_cast<double>(p.n) * static_cast<double>(p.k);
  // No std::min<double> here: an out-of-line copy of that inline template compiled with this
  // file's flags could be the one the linker keeps for the portable code too.
  int nt = threads > 1 ? threads : 1;
  const double by_work = std::floor(macs / 1.0e6) + 1.0;  // >= ~1M MACs per thread
  if (by_work < static_cast<double>(nt)) nt = static_cast<int>(by_work);
  nt = static_cast<int>(std::min<Index>(nt, units));
  nt = std::min(nt, available_threads());
  if (nt <= 1) {
    gemm_serial<K>(p);
  } else {
    gemm_threaded<K>(p, split_rows, units, nt);
  }
}
