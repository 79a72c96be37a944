// A reduced-precision copy of an nn::Model for batch-1 live inference: the weights of every
// Dense are stored as 16-bit floats (IEEE fp16 or bfloat16), everything else (biases,
// activations, residual sums, z-score, every accumulation) stays fp32.
//
// Why. At batch 1 the network is a chain of matrix-vector products, bound by reading the weights
// (the paper's network: 1.22 M weights, 4.9 MB in fp32). Halving the bytes read roughly halves
// the time; the products are accumulated in fp32, so the only error is the rounding of each
// weight to 16 bits (relative 2^-11 for fp16, 2^-8 for bf16).
//
// Layout. One contiguous, 64-byte aligned buffer of uint16_t holds every Dense's weights in the
// order the forward pass reads them. A Dense of `outputs x inputs` is stored ROW-MAJOR (one row
// per output, inputs contiguous), each row padded with zeros to a multiple of 32 halves
// (64 bytes), so each row starts on a cache line and the kernel needs no tail handling.
//
// Kernels, chosen at run time (nn/kernels.h half_gemv: nn/half_gemv_avx512.cpp and
// nn/half_gemv_avx2.cpp). On AVX-512 rows are processed four at a time with two accumulators
// each (8 independent FMA chains; AVX2: four 8-wide accumulators each) and a software prefetch
// of the next four rows; weights are widened with vcvtph2ps (fp16) or a 16-bit shift (bf16). Successive calls with one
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

enum class HalfFormat { fp16, bf16 };
const char* to_string(HalfFormat format);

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
    std::size_t stride_ = 0;  // floats per buffer
    std::uint64_t calls_ = 0; // runs so far: odd ones visit the rows in reverse (see run_impl)
  };

  // Converts `model` (any chain of ZScore / Dense / Activation / ResidualBlock layers). Throws
  // nn::ShapeError if the chain is empty or its sizes do not connect, or if a weight is out of
  // the format's range (|w| > 65504 for fp16: would become infinity).
  explicit HalfModel(const nn::Model& model, HalfFormat format = HalfFormat::fp16);

  HalfFormat format() const { return format_; }
  nn::Index inputs() const { return inputs_; }
  nn::Index outputs() const { return outputs_; }
  // Bytes of the 16-bit weight buffer (padding included).
  std::size_t weight_bytes() const { return weights_.size() * sizeof(std::uint16_t); }

  // True when run() uses a SIMD kernel: the AVX2 or AVX-512 path chosen at run time
  // (nn/cpu_features.h); false on the portable path.
  static bool simd();

  // One sample: in has inputs() floats, out outputs() floats (checked: nn::ShapeError); in and
  // out may alias. Uses the SIMD kernel when simd(), else run_scalar.
  void run(std::span<const float> in, std::span<float> out, Scratch& scratch) const;
  // The portable path, always available.
  void run_scalar(std::span<const float> in, std::span<float> out, Scratch& scratch) const;
  // Row after row: in is rows x inputs(), out rows x outputs() (row-major; checked).
  void run_rows(std::span<const float> in, std::span<float> out, Scratch& scratch) const;

 private:
  struct HDense {
    nn::Index inputs = 0, outputs = 0;
    nn::Index stride = 0;         // halves per stored row: inputs rounded up to 32
    std::size_t offset = 0;       // first half of row 0 in weights_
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
  void dense_forward(const HDense& d, const float* x, float* y, bool reverse) const;
  void add_dense(const nn::Dense& d, const float* params, std::vector<HDense>& into);
  void prepare(Scratch& scratch) const;

  HalfFormat format_;
  nn::Index inputs_ = 0, outputs_ = 0;
  nn::Index max_width_ = 0;  // widest layer input/output, rounded up to 32
  std::vector<Step> steps_;
  std::vector<std::uint16_t, detail::AlignedAllocator<std::uint16_t>> weights_;  // every Dense, in run order
};

}  // namespace posemend
