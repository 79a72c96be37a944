// A reduced-precision copy of an nn::Model for batch-1 live inference: the weights of every
// Dense are stored as 16-bit floats (IEEE fp16 or bfloat16) or as int8 with one fp32 scale per
// output row; everything else (biases, activations, residual sums, z-score, every accumulation)
// stays fp32.
//
// Why. At batch 1 the network is a chain of matrix-vector products, bound by reading the weights
// (the paper's network: 1.22 M weights, 4.9 MB in fp32). Halving the bytes read roughly halves
// the time; the products are accumulated in fp32, so the only error is the rounding of each
// weight to 16 bits (relative 2^-11 for fp16, 2^-8 for bf16). int8 quarters the bytes.
//
// int8 (symmetric, per output channel). Row o of a Dense gets scale_o = max_i |w_oi| / 127 (an
// all-zero row: scale 0, every q 0) and q_oi = round_to_nearest_even(w_oi / scale_o), clamped to
// [-127, 127]. The product dequantises on the fly: each q is widened exactly to fp32 and FMA'd with
// the fp32 activations, and the row's fp32 sum is multiplied by scale_o (then the fp32 bias is
// added). So |w_oi - scale_o q_oi| <= scale_o / 2, and a row's product is off the fp32 one by at
// most scale_o / 2 * sum_i |x_i| plus fp32 summation rounding (tests/test_int8_weights.cpp).
//
// w8a8 (int8 weights and activations, 2026-12-25): the weights as int8 above, and each Dense's
// input vector quantised on the fly the same way, one scale per vector: sx = max_i |x_i| / 127,
// q_i = round_to_nearest_even(x_i / sx) in [-127, 127]. The product is an integer sum,
// sum_i w_oi q_i, exact (AVX512-VNNI's vpdpbusd on u = q + 128, less 128 sum_i w_oi; on other
// AVX2 CPUs vpmaddwd on both widened to 16 bits; or the same integer loop portably), times sx and then scale_o. So every path gives the same bits; the error
// against fp32 adds the activations' rounding (|x_i - sx q_i| <= sx / 2) to the weights'. Rows
// are padded to 64 int8 (the VNNI step).
//
// Layout. One contiguous, 64-byte aligned buffer holds every Dense's weights in the order the
// forward pass reads them (uint16_t for fp16/bf16, int8 for int8). A Dense of `outputs x inputs`
// is stored ROW-MAJOR (one row per output, inputs contiguous), each row padded with zeros to a
// multiple of 32 elements (64 bytes of halves, 32 of int8), so each row starts 32-byte aligned
// and the kernel needs no tail handling.
//
// Kernels, chosen at run time (nn/kernels.h half_gemv and int8_gemv: nn/half_gemv_avx512.cpp and
// nn/half_gemv_avx2.cpp, one loop per ISA for every format). On AVX-512 rows are processed four
// at a time with two accumulators each (8 independent FMA chains; AVX2: four 8-wide accumulators
// each) and a software prefetch of the next four rows; weights are widened with vcvtph2ps (fp16),
// a 16-bit shift (bf16) or vpmovsxbd + vcvtdq2ps (int8). Successive calls with one
// Scratch visit the rows in alternating order (same results) so that the rows read last, still
// in L2, are read first. A portable scalar path (run_scalar) computes the same thing with the same
// rounded weights; it is what runs on the portable path, and tests call it
// explicitly. The paths differ only in the order of the fp32 sums.
//
// Thread safety: const after construction; run writes only into the caller-owned Scratch, so
// one HalfModel serves many threads with one Scratch each.
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <span>
#include <vector>

#include "nn/model.h"

namespace posemend {

namespace detail {
// 64-byte aligned storage for the weight buffer and the scratch vectors.
template <class T>
struct AlignedAllocator {
  using value_type = T;
  static constexpr std::align_val_t kAlign{64};
  AlignedAllocator() = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlign)); }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, kAlign); }
  template <class U>
  bool operator==(const AlignedAllocator<U>&) const noexcept { return true; }
};
}  // namespace detail

// The stored weights' format. HalfFormat is the name from before int8 (kept for callers).
enum class WeightFormat { fp16, bf16, int8, w8a8 };
using HalfFormat = WeightFormat;
const char* to_string(WeightFormat format);

// Per-row symmetric int8 quantisation (the header's rule): q gets row.size() values, returns
// the row's scale (0 for an all-zero row). Throws CheckError if a weight is not finite.
// Exposed for tests.
float quantise_int8_row(std::span<const float> row, std::span<std::int8_t> q);

// Round-to-nearest-even conversions (portable bit manipulation; NaN stays NaN, overflow gives
// infinity, fp16 subnormals are kept). Exposed for tests.
std::uint16_t float_to_fp16(float f);
float fp16_to_float(std::uint16_t h);
std::uint16_t float_to_bf16(float f);
float bf16_to_float(std::uint16_t h);

class HalfModel {
 public:
  // Per-call buffers: three fp32 vectors of the widest (padded) layer, 64-byte aligned. Sized
  // on first use with a model; reuse it so that run() does not allocate.
  class Scratch {
   private:
    friend class HalfModel;
    std::vector<float, detail::AlignedAllocator<float>> data_;
    std::vector<std::uint8_t, detail::AlignedAllocator<std::uint8_t>> quantised_;  // w8a8: one input vector as q + 128
    std::size_t stride_ = 0;  // floats per buffer
    std::uint64_t calls_ = 0; // runs so far: odd ones visit the rows in reverse (see run_impl)
  };

  // Converts `model` (any chain of ZScore / Dense / Activation / ResidualBlock layers). Throws
  // CheckError if the chain is empty, holds another layer kind, or its sizes do not connect,
  // or if a weight is out of the format's range (|w| > 65504 for fp16: would become infinity;
  // int8: a non-finite weight).
  explicit HalfModel(const nn::Model& model, HalfFormat format = HalfFormat::fp16);

  HalfFormat format() const { return format_; }
  nn::Index inputs() const { return inputs_; }
  nn::Index outputs() const { return outputs_; }
  // Bytes of the weight buffer (padding included; int8: with the fp32 row scales; w8a8: and the
  // int32 row sums).
  std::size_t weight_bytes() const;

  // True when run() uses a SIMD kernel: the AVX2 or AVX-512 path chosen at run time
  // (nn/cpu_features.h); false on the portable path.
  static bool simd();

  // One sample: in has inputs() floats, out outputs() floats (checked: CheckError); in and
  // out may alias. Uses the SIMD kernel when simd(), else run_scalar.
  void run(std::span<const float> in, std::span<float> out, Scratch& scratch) const;
  // The portable path, always available.
  void run_scalar(std::span<const float> in, std::span<float> out, Scratch& scratch) const;
  // Row after row: in is rows x inputs(), out rows x outputs() (row-major; checked).
  void run_rows(std::span<const float> in, std::span<float> out, Scratch& scratch) const;

 private:
  struct HDense {
    nn::Index inputs = 0, outputs = 0;
    nn::Index stride = 0;         // elements per stored row: inputs rounded up to 32
    std::size_t offset = 0;       // first element of row 0 in weights_ (int8: weights8_)
    std::vector<float> scale;     // int8, w8a8: outputs row scales; else empty
    std::vector<std::int32_t> row_sum;  // w8a8: sum of each row's int8 weights
    nn::ActivationSpec act;
    std::vector<float> bias;      // outputs
  };
  struct Step {
    enum class Kind { zscore_normalise, zscore_denormalise, dense, activation, residual } kind;
    nn::Index size = 0;                // input size of the step
    std::vector<float> mean, std;      // zscore
    nn::ActivationSpec act;            // activation
    std::vector<HDense> dense;         // dense: one; residual: the block's k
  };
  template <bool kSimd>
  void run_impl(const float* in, float* out, Scratch& scratch) const;
  template <bool kSimd>
  void dense_forward(const HDense& d, const float* x, float* y, bool reverse, std::uint8_t* quantised) const;
  void add_dense(const nn::Dense& d, const float* params, std::vector<HDense>& into);
  void store_half_rows(const nn::ConstMatMap& w, const HDense& h);
  void store_int8_rows(const nn::ConstMatMap& w, HDense& h);
  void add_layer(const nn::Layer& layer, std::size_t index, const float* params, Step& s);
  void prepare(Scratch& scratch) const;

  HalfFormat format_;
  nn::Index inputs_ = 0, outputs_ = 0;
  nn::Index max_width_ = 0;  // widest layer input/output, rounded up to 32
  std::vector<Step> steps_;
  std::vector<std::uint16_t, detail::AlignedAllocator<std::uint16_t>> weights_;  // fp16/bf16: every Dense, in run order
  std::vector<std::int8_t, detail::AlignedAllocator<std::int8_t>> weights8_;     // int8, w8a8: every Dense, in run order
};

}  // namespace posemend
