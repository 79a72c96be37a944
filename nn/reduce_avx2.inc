// Horizontal sum of a ymm's eight int32 lanes, for the 256-bit w8a8 kernels (nn/half_gemv_avx2.cpp,
// nn/gemv_avxvnni.cpp). Each includes this inside its own anonymous namespace, so each object has
// its own copy compiled with its flags (no shared inline code: scripts/check_isa_objects.sh).
// Needs <immintrin.h> and <cstdint> before it.
std::int32_t reduce_epi32(__m256i v) {
  const __m128i s = _mm_add_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  const __m128i h = _mm_add_epi32(s, _mm_unpackhi_epi64(s, s));
  return _mm_cvtsi128_si32(_mm_add_epi32(h, _mm_shuffle_epi32(h, 1)));
}
