// The row loop of the x86 w8a8 kernels (nn/kernels.h w8a8_gemv: nn/gemv_avx512vnni.cpp,
// nn/gemv_avxvnni.cpp, nn/half_gemv_avx2.cpp). Each includes this inside its own anonymous
// namespace, so each object has its own copy compiled with its flags (no shared inline code:
// scripts/check_isa_objects.sh). Needs <immintrin.h>, <cstdint> and nn/kernels.h before it.
//
// A dot product D gives:
//   using Acc;                                   the accumulator vector (int32 lanes)
//   static constexpr Index kBytes;               bytes of x and w one dot() takes (divides 64)
//   static Acc zero();
//   static Acc dot(Acc acc, const std::uint8_t* x, const std::int8_t* w);  acc + the exact
//                                                products of kBytes u and w bytes (aligned)
//   static std::int32_t sum(Acc a, Acc b);       every lane of a and b added
// Four rows at a time share each x vector, with two accumulators per row (one per row left
// vpdpbusd waiting on its latency: the AVX512-VNNI kernel ran 21.3 us with one, 19.1-19.3 with
// two), and a prefetch of the next four rows' cache lines. The sums are integers, exact, so the
// order of the accumulation does not matter: every kernel gives the portable loop's bits.

// Horizontal sum of a ymm's eight int32 lanes (the 256-bit kernels' D::sum).
[[maybe_unused]] std::int32_t reduce_epi32(__m256i v) {
  const __m128i s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  const __m128i h = _mm_add_epi32(s, _mm_unpackhi_epi64(s, s));
  return _mm_cvtsi128_si32(_mm_add_epi32(h, _mm_shuffle_epi32(h, 1)));
}

template <class D>
void w8a8_rows(const std::int8_t* w, const std::int32_t* row_sum, Index rows, Index stride, bool reverse,
               const std::uint8_t* x, float sx, float* y) {
  constexpr Index kPair = 2 * D::kBytes;
  const Index pairs_end = stride / kPair * kPair;
  const Index blocks = rows / 4;
  for (Index bi = 0; bi < blocks; ++bi) {
    const Index r = 4 * (reverse ? blocks - 1 - bi : bi);
    const std::int8_t* row[4] = {w + r * stride, w + (r + 1) * stride, w + (r + 2) * stride, w + (r + 3) * stride};
    const bool prefetch = bi + 1 < blocks;
    const std::int8_t* next = reverse ? row[0] - 4 * stride : row[0] + 4 * stride;
    auto prefetch_lines = [&](Index k, Index bytes) {  // the lines of the next rows that [k, k + bytes) starts
      if (!prefetch) return;
      for (Index line = (k + 63) / 64 * 64; line < k + bytes; line += 64) {
        for (int q = 0; q < 4; ++q) _mm_prefetch(reinterpret_cast<const char*>(next + q * stride + line), _MM_HINT_T0);
      }
    };
    typename D::Acc acc[4][2];
    for (auto& a : acc) a[0] = a[1] = D::zero();
    for (Index k = 0; k < pairs_end; k += kPair) {
      prefetch_lines(k, kPair);
      for (int q = 0; q < 4; ++q) {
        acc[q][0] = D::dot(acc[q][0], x + k, row[q] + k);
        acc[q][1] = D::dot(acc[q][1], x + k + D::kBytes, row[q] + k + D::kBytes);
      }
    }
    for (Index k = pairs_end; k < stride; k += D::kBytes) {
      prefetch_lines(k, D::kBytes);
      for (int q = 0; q < 4; ++q) acc[q][0] = D::dot(acc[q][0], x + k, row[q] + k);
    }
    for (int q = 0; q < 4; ++q) y[r + q] = static_cast<float>(D::sum(acc[q][0], acc[q][1]) - 128 * row_sum[r + q]) * sx;
  }
  for (Index r = 4 * blocks; r < rows; ++r) {
    const std::int8_t* w0 = w + r * stride;
    typename D::Acc a = D::zero();
    for (Index k = 0; k < stride; k += D::kBytes) a = D::dot(a, x + k, w0 + k);
    y[r] = static_cast<float>(D::sum(a, D::zero()) - 128 * row_sum[r]) * sx;
  }
}
