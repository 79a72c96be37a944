// int8 weights and int8 activations (infer/half_model.h, WeightFormat::w8a8): the SIMD kernels
// against the integer loop they replace (exactly: the sums are integers), the product on every
// path against the exact fp32-weight product within the bound the two quantisations allow, and
// the precision's name.
//
// Bound. For one row with inputs x_j, weights w_j, row scale s (|w_j - s q_j| <= s / 2) and the
// vector's activation scale a = max |x| / 127 (|x_j - a p_j| <= a / 2 up to the rounding of
// x_j * (127 / max |x|), well under 1e-6 a), every path computes y~ = fl(fl(float(D) a) s) with D =
// sum_j q_j p_j exact. Then
//   |y~ - sum w_j x_j| <= |sum (w_j - s q_j) x_j| + s |sum q_j (x_j - a p_j)| + 3u |s a D|
//                      <= (s / 2) sum |x_j| + (s a / 2)(1 + 1e-6) sum |q_j| + 3u s a sum |q_j p_j|.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "infer/denoiser.h"
#include "infer/half_model.h"
#include "nn/kernels.h"
#include "nn/model.h"

namespace test_w8a8 {

using namespace posemend;
using nn::Index;

namespace {

constexpr double kU = 0x1p-24;

// One Dense (outputs x inputs, identity activation, zero bias), rows of different magnitudes.
nn::Model one_dense(Index outputs, Index inputs, std::mt19937_64& rng, std::vector<float>& w) {
  nn::Model m;
  nn::Dense dense{inputs, outputs, {nn::ActivationKind::identity, 0.0f}, 0, outputs * inputs};
  m.layers = {dense};
  m.params = nn::Vector::Zero(dense.parameter_count());
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::uniform_real_distribution<float> mag(-2.0f, 1.0f);
  w.assign(static_cast<std::size_t>(outputs * inputs), 0.0f);
  for (Index o = 0; o < outputs; ++o) {
    const float s = std::pow(10.0f, mag(rng));
    for (Index i = 0; i < inputs; ++i) {
      const float v = o % 5 == 2 ? 0.0f : s * g(rng);
      w[static_cast<std::size_t>(o * inputs + i)] = v;
      m.params[o + i * outputs] = v;  // column-major weight map
    }
  }
  return m;
}

const std::vector<std::pair<Index, Index>> kShapes = {{1, 1}, {3, 31}, {4, 64}, {5, 65}, {9, 100}, {13, 7}, {33, 129}, {112, 1000}};

}  // namespace

// Each SIMD kernel the CPU can run (nn/kernels.h w8a8_kernel: AVX2's vpmaddwd, AVX-VNNI's and
// AVX512-VNNI's vpdpbusd; one the CPU lacks is skipped with a message), and the one each path's
// table holds, gives the integer loop's result to the bit: the same integer sums and the same single float multiplication. Activations include
// 0 and 255 and weights +-127, the extremes of a 16-bit pair sum (which vpmaddubsw would
// saturate).
TEST(W8a8, SimdKernelsGiveTheIntegerLoopsResultExactly) {
  using nn::detail::W8a8Kernel;
  std::vector<std::pair<std::string, nn::detail::W8a8Fn>> kernels;
  for (const auto& [which, name] : {std::pair{W8a8Kernel::avx2, "AVX2 (vpmaddwd)"}, std::pair{W8a8Kernel::avx_vnni, "AVX-VNNI"},
                                    std::pair{W8a8Kernel::avx512_vnni, "AVX512-VNNI"}}) {
    if (const nn::detail::W8a8Fn fn = nn::detail::w8a8_kernel(which)) {
      kernels.emplace_back(name, fn);
    } else {
      std::cout << "[  SKIPPED ] the " << name << " w8a8 kernel: this CPU lacks its instruction set\n";
    }
  }
  for (const nn::Isa isa : {nn::Isa::avx2, nn::Isa::avx512}) {
    const nn::detail::Kernels* k = nn::detail::kernels_for(isa);
    if (k != nullptr && k->w8a8_gemv != nullptr) kernels.emplace_back(std::string(to_string(isa)) + " table", k->w8a8_gemv);
  }
  for (const auto& [name, kernel] : kernels) {
    SCOPED_TRACE(name);
    std::mt19937_64 rng(4);
    std::uniform_int_distribution<int> wq(-127, 127), xq(0, 255);
    for (const Index rows : {1, 3, 4, 5, 64, 1000})
      for (const Index stride : {64, 128, 1024}) {
        std::vector<std::int8_t, detail::AlignedAllocator<std::int8_t>> w(static_cast<std::size_t>(rows * stride));
        std::vector<std::uint8_t, detail::AlignedAllocator<std::uint8_t>> x(static_cast<std::size_t>(stride));
        std::vector<std::int32_t> sums(static_cast<std::size_t>(rows), 0);
        for (auto& v : x) v = static_cast<std::uint8_t>(xq(rng));
        x[0] = 255;
        x[1] = 255;
        x[2] = 0;
        for (Index r = 0; r < rows; ++r)
          for (Index i = 0; i < stride; ++i) {
            // Row 0 all +127 (with the 255s: the largest pair sums), row 1 all -127.
            const int q = r == 0 ? 127 : r == 1 ? -127 : wq(rng);
            w[static_cast<std::size_t>(r * stride + i)] = static_cast<std::int8_t>(q);
            sums[static_cast<std::size_t>(r)] += q;
          }
        const float sx = 0.0123f;
        std::vector<float> got(static_cast<std::size_t>(rows)), back(got.size());
        kernel(w.data(), sums.data(), rows, stride, false, x.data(), sx, got.data());
        kernel(w.data(), sums.data(), rows, stride, true, x.data(), sx, back.data());
        for (Index r = 0; r < rows; ++r) {
          std::int32_t d = 0;
          for (Index i = 0; i < stride; ++i)
            d += static_cast<std::int32_t>(w[static_cast<std::size_t>(r * stride + i)]) * (static_cast<std::int32_t>(x[static_cast<std::size_t>(i)]) - 128);
          const float want = static_cast<float>(d) * sx;
          EXPECT_EQ(got[static_cast<std::size_t>(r)], want) << rows << "x" << stride << " row " << r;
          EXPECT_EQ(back[static_cast<std::size_t>(r)], want) << "reversed row order";
        }
      }
  }
  if (kernels.empty()) GTEST_SKIP() << "no w8a8 SIMD kernel on this CPU or build: the w8a8 product runs the portable integer loop";
}

// On every path (portable; AVX2; AVX-512, with VNNI where the CPU has it), within the bound above against the exact product of the original weights, the
// bound of the right order (the worst row uses more than 1e-3 of it), and the paths agree (they
// compute the same integers; compared within 4 roundings to stay independent of how a compiler
// vectorises the scaling loops).
TEST(W8a8, ProductIsWithinTheBoundOfBothQuantisationsOnEveryPath) {
  std::mt19937_64 rng(5);
  for (const auto& [outputs, inputs] : kShapes) {
    SCOPED_TRACE(std::to_string(outputs) + "x" + std::to_string(inputs));
    std::vector<float> w;
    const nn::Model m = one_dense(outputs, inputs, rng, w);
    const HalfModel h(m, WeightFormat::w8a8);
    std::normal_distribution<float> g(0.0f, 3.0f);
    std::vector<float> x(static_cast<std::size_t>(inputs));
    for (float& v : x) v = g(rng);
    double amax = 0, abs_x = 0;
    for (float v : x) {
      amax = std::max(amax, std::abs(static_cast<double>(v)));
      abs_x += std::abs(static_cast<double>(v));
    }
    const double a = amax / 127.0;
    std::vector<float> reference;
    double worst_fraction = 0;
    for (const nn::Isa isa : {nn::Isa::portable, nn::Isa::avx2, nn::Isa::avx512}) {
      if (nn::detail::kernels_for(isa) == nullptr) {
        std::cout << "[  SKIPPED ] the w8a8 " << to_string(isa) << " path: this CPU lacks its instruction set\n";
        continue;
      }
      const nn::detail::ScopedIsa path(isa);
      HalfModel::Scratch s;
      std::vector<float> y(static_cast<std::size_t>(outputs));
      h.run(x, y, s);
      if (reference.empty()) reference = y;
      std::vector<std::int8_t> q(static_cast<std::size_t>(inputs));
      for (Index o = 0; o < outputs; ++o) {
        const auto u = static_cast<std::size_t>(o);
        const std::span<const float> row(w.data() + o * inputs, static_cast<std::size_t>(inputs));
        const double sw = quantise_int8_row(row, q);
        double exact = 0, abs_q = 0, abs_qp = 0;
        for (Index i = 0; i < inputs; ++i) {
          const auto k = static_cast<std::size_t>(i);
          exact += static_cast<double>(row[k]) * static_cast<double>(x[k]);
          abs_q += std::abs(static_cast<double>(q[k]));
          abs_qp += std::abs(static_cast<double>(q[k])) * (std::abs(static_cast<double>(x[k])) / (a > 0 ? a : 1) + 0.5);
        }
        const double bound = 0.5 * sw * abs_x + 0.5 * sw * a * (1 + 1e-6) * abs_q + 3 * kU * sw * a * abs_qp;
        const double err = std::abs(static_cast<double>(y[u]) - exact);
        EXPECT_LE(err, bound) << to_string(isa) << " row " << o;
        if (bound > 0) worst_fraction = std::max(worst_fraction, err / bound);
        EXPECT_LE(std::abs(static_cast<double>(y[u]) - static_cast<double>(reference[u])), 4 * kU * std::abs(static_cast<double>(reference[u])))
            << to_string(isa) << " against the portable path, row " << o;
      }
    }
    if (outputs * inputs >= 64) EXPECT_GT(worst_fraction, 1e-3);
  }
}

// A non-finite input gives non-finite outputs (as an fp32 product would), not garbage integers.
TEST(W8a8, NonFiniteInputGivesNonFiniteOutputs) {
  std::mt19937_64 rng(6);
  std::vector<float> w;
  const HalfModel h(one_dense(8, 40, rng, w), WeightFormat::w8a8);
  std::vector<float> x(40, 0.5f), y(8);
  x[7] = std::numeric_limits<float>::infinity();
  HalfModel::Scratch s;
  h.run(x, y, s);
  for (float v : y) EXPECT_FALSE(std::isfinite(v));
}

TEST(W8a8, PrecisionNameAndFormat) {
  EXPECT_EQ(parse_weight_precision("w8a8"), WeightPrecision::kW8a8);
  EXPECT_STREQ(to_string(WeightPrecision::kW8a8), "w8a8");
  std::mt19937_64 rng(7);
  std::vector<float> w;
  const HalfModel h(one_dense(3, 70, rng, w), WeightFormat::w8a8);
  EXPECT_STREQ(to_string(h.format()), "w8a8");
  EXPECT_EQ(h.weight_bytes(), 3u * 128u + 3u * 4u + 3u * 4u) << "rows padded to 64 int8, one fp32 scale and one int32 sum per row";
}

}  // namespace test_w8a8
