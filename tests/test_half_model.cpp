// The reduced-precision inference path (infer/half_model.h): the 16-bit conversions, agreement
// with the fp32 model (exactly up to fp32 summation order against the model with its weights
// rounded the same way; within a stated tolerance against the original), the scalar fallback
// against the SIMD kernel, and rejected shapes.
//
// Tolerances, relative to s = max(1, max |y_fp32|) over the row:
//   against the model with the SAME rounded weights in fp32 (nn::forward): 2e-5 * s (only the
//     order of fp32 sums differs);
//   against the original fp32 model: fp16 4e-3 * s, bf16 3e-2 * s (weight rounding 2^-11 and
//     2^-8 relative, growing through up to five layers; measured maxima over these cases:
//     1.2e-3 and 8.3e-3); int8 5e-2 * s (each weight within 2^-8 of its row's largest; measured maximum 2.4e-2;
//     the per-row bound itself is tested in tests/test_int8_weights.cpp);
//   scalar fallback against SIMD: 2e-5 * s.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#if defined(__F16C__)
#include <immintrin.h>
#endif

#include "infer/denoiser.h"
#include "infer/half_model.h"
#include "nn/kernels.h"
#include "nn/model.h"

namespace test_half_model {

using namespace posemend;
using nn::Index;

namespace {

struct Case {
  nn::ModelSpec spec;
  std::string name;
};

std::vector<Case> cases() {
  std::vector<Case> out;
  for (auto kind : {nn::ActivationKind::identity, nn::ActivationKind::relu, nn::ActivationKind::leaky_relu,
                    nn::ActivationKind::elu}) {
    for (Index blocks : {0, 1, 2}) {
      nn::ModelSpec s;
      s.kind = nn::ModelKind::resnet;
      s.inputs = 112;
      s.outputs = 112;
      s.width = 200;
      s.blocks = blocks;
      s.layers_per_block = blocks == 2 ? 2 : 1;
      s.activation = {kind, kind == nn::ActivationKind::elu ? 1.0f : 0.1f};
      s.seed = static_cast<std::uint64_t>(blocks * 10 + static_cast<int>(kind));
      out.push_back({s, "resnet_" + nn::to_string(kind) + "_blocks" + std::to_string(blocks)});
    }
    nn::ModelSpec s;  // odd sizes: padding and row remainders
    s.kind = nn::ModelKind::simple;
    s.inputs = 13;
    s.outputs = 7;
    s.width = 50;
    s.blocks = 2;
    s.activation = {kind, 0.2f};
    s.seed = 99;
    out.push_back({s, "simple_odd_" + nn::to_string(kind)});
  }
  nn::ModelSpec paper;  // the paper's network
  paper.seed = 5;
  out.push_back({paper, "paper"});
  return out;
}

// A model with random biases and fitted, non-trivial z-scores.
nn::Model make_model(const nn::ModelSpec& spec, std::mt19937_64& rng) {
  nn::Model m = nn::build_model(spec);
  std::uniform_real_distribution<float> u(-0.1f, 0.1f);
  for (Index i = 0; i < m.params.size(); ++i) m.params[i] += u(rng);
  nn::Matrix x(spec.inputs, 64), t(spec.outputs, 64);
  std::normal_distribution<float> g(0.0f, 1.0f);
  for (Index i = 0; i < x.size(); ++i) x.data()[i] = 0.3f + 2.0f * g(rng) * static_cast<float>(1 + i % 3);
  for (Index i = 0; i < t.size(); ++i) t.data()[i] = -0.2f + 0.5f * g(rng);
  nn::fit_zscore(m, x, t);
  return m;
}

// Random rows and structured ones: zeros, a constant, one-hot, a ramp, large values, and an
// occlusion-like row (zero positions, identity quaternions).
std::vector<std::vector<float>> inputs_for(Index n, std::mt19937_64& rng) {
  std::vector<std::vector<float>> rows;
  std::normal_distribution<float> g(0.0f, 1.0f);
  for (int r = 0; r < 20; ++r) {
    std::vector<float> v(static_cast<std::size_t>(n));
    for (float& f : v) f = g(rng) * (r < 10 ? 1.0f : 5.0f);
    rows.push_back(v);
  }
  rows.emplace_back(static_cast<std::size_t>(n), 0.0f);
  rows.emplace_back(static_cast<std::size_t>(n), 1.5f);
  for (Index k : {Index{0}, n / 2, n - 1}) {
    std::vector<float> v(static_cast<std::size_t>(n), 0.0f);
    v[static_cast<std::size_t>(k)] = 3.0f;
    rows.push_back(v);
  }
  std::vector<float> ramp(static_cast<std::size_t>(n)), big(static_cast<std::size_t>(n)), occl(static_cast<std::size_t>(n));
  for (Index i = 0; i < n; ++i) {
    ramp[static_cast<std::size_t>(i)] = -1.0f + 2.0f * static_cast<float>(i) / static_cast<float>(n);
    big[static_cast<std::size_t>(i)] = (i % 2 == 0 ? 100.0f : -60.0f);
    occl[static_cast<std::size_t>(i)] = (i % 7 == 6) ? 1.0f : 0.0f;
  }
  rows.push_back(ramp);
  rows.push_back(big);
  rows.push_back(occl);
  return rows;
}

std::vector<float> run_fp32(const nn::Model& m, const std::vector<float>& in, nn::Workspace& ws) {
  const nn::ConstMatMap x(in.data(), m.inputs(), 1);
  const auto y = nn::forward(m, x, ws);
  return std::vector<float>(y.data(), y.data() + y.size());
}

// The model with every Dense weight rounded to `format` (biases untouched: they stay fp32);
// int8: each output row replaced by scale * q (fp32 products, within 2^-24 of the dequantised value).
nn::Model rounded(const nn::Model& m, HalfFormat format) {
  nn::Model r = m;
  auto round_dense = [&](const nn::Dense& d) {
    float* w = r.params.data() + d.weight_offset;
    if (format == HalfFormat::int8) {
      std::vector<float> row(static_cast<std::size_t>(d.inputs));
      std::vector<std::int8_t> q(row.size());
      for (Index o = 0; o < d.outputs; ++o) {  // column-major: row o is w[o + i * outputs]
        for (Index i = 0; i < d.inputs; ++i) row[static_cast<std::size_t>(i)] = w[o + i * d.outputs];
        const float scale = quantise_int8_row(row, q);
        for (Index i = 0; i < d.inputs; ++i) w[o + i * d.outputs] = scale * static_cast<float>(q[static_cast<std::size_t>(i)]);
      }
      return;
    }
    for (Index i = 0; i < d.inputs * d.outputs; ++i)
      w[i] = format == HalfFormat::fp16 ? fp16_to_float(float_to_fp16(w[i])) : bf16_to_float(float_to_bf16(w[i]));
  };
  for (const nn::Layer& l : r.layers) {
    if (const auto* d = std::get_if<nn::Dense>(&l)) round_dense(*d);
    if (const auto* b = std::get_if<nn::ResidualBlock>(&l))
      for (const nn::Dense& d : b->dense) round_dense(d);
  }
  return r;
}

float scale_of(const std::vector<float>& y) {
  float s = 1.0f;
  for (float v : y) s = std::max(s, std::abs(v));
  return s;
}

float max_diff(const std::vector<float>& a, const std::vector<float>& b) {
  float d = 0.0f;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

}  // namespace

TEST(HalfModel, Fp16ConversionRoundTripsEveryHalf) {
  for (std::uint32_t h = 0; h < 0x10000u; ++h) {
    const auto hh = static_cast<std::uint16_t>(h);
    const float f = fp16_to_float(hh);
    if (std::isnan(f)) {
      EXPECT_TRUE(std::isnan(fp16_to_float(float_to_fp16(f)))) << h;
      continue;
    }
    ASSERT_EQ(float_to_fp16(f), hh) << "half 0x" << std::hex << h;
  }
  EXPECT_EQ(float_to_fp16(65504.0f), 0x7bffu);
  EXPECT_EQ(float_to_fp16(65519.0f), 0x7bffu);
  EXPECT_EQ(float_to_fp16(65520.0f), 0x7c00u);  // the tie rounds to even: infinity
  EXPECT_EQ(float_to_fp16(1.0f + 0x1p-11f), 0x3c00u);  // tie to even (down)
  EXPECT_EQ(float_to_fp16(1.0f + 3 * 0x1p-11f), 0x3c02u);  // tie to even (up)
  EXPECT_EQ(float_to_fp16(0x1p-25f), 0x0000u);  // half the smallest subnormal: tie to zero
  EXPECT_EQ(float_to_fp16(0x1p-24f), 0x0001u);
}

TEST(HalfModel, Fp16ConversionMatchesTheHardware) {
#if defined(__F16C__)
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::uint32_t> bits;
  for (int i = 0; i < 200000; ++i) {
    std::uint32_t b = bits(rng);
    if (i % 2 == 0) b = (b & 0x807fffffu) | ((100u + b % 50u) << 23);  // mostly in and around the half range
    const float f = std::bit_cast<float>(b);
    if (std::isnan(f)) continue;
    const auto hw = static_cast<std::uint16_t>(_cvtss_sh(f, _MM_FROUND_TO_NEAREST_INT));
    ASSERT_EQ(float_to_fp16(f), hw) << "float 0x" << std::hex << b;
    ASSERT_EQ(std::bit_cast<std::uint32_t>(fp16_to_float(hw)), std::bit_cast<std::uint32_t>(_cvtsh_ss(hw)));
  }
#else
  GTEST_SKIP() << "built without F16C";
#endif
}

TEST(HalfModel, Bf16ConversionRoundsToNearestEven) {
  EXPECT_EQ(float_to_bf16(1.0f), 0x3f80u);
  EXPECT_EQ(float_to_bf16(std::bit_cast<float>(0x3f808000u)), 0x3f80u);  // tie, even below
  EXPECT_EQ(float_to_bf16(std::bit_cast<float>(0x3f818000u)), 0x3f82u);  // tie, even above
  EXPECT_EQ(float_to_bf16(std::bit_cast<float>(0x3f808001u)), 0x3f81u);
  EXPECT_TRUE(std::isnan(bf16_to_float(float_to_bf16(std::nanf("")))));
  for (std::uint32_t h = 0; h < 0x10000u; ++h) {
    const float f = bf16_to_float(static_cast<std::uint16_t>(h));
    if (!std::isnan(f)) {
      ASSERT_EQ(float_to_bf16(f), h);
    }
  }
}

TEST(HalfModel, MatchesTheFp32ModelForEveryActivationAndBlockCount) {
  std::mt19937_64 rng(11);
  for (const Case& c : cases()) {
    const nn::Model m = make_model(c.spec, rng);
    const auto rows = inputs_for(c.spec.inputs, rng);
    for (HalfFormat format : {HalfFormat::fp16, HalfFormat::bf16, HalfFormat::int8}) {
      SCOPED_TRACE(c.name + " " + to_string(format));
      const HalfModel h(m, format);
      ASSERT_EQ(h.inputs(), c.spec.inputs);
      ASSERT_EQ(h.outputs(), c.spec.outputs);
      const nn::Model mr = rounded(m, format);
      const float tol = format == HalfFormat::fp16 ? 4e-3f : format == HalfFormat::bf16 ? 3e-2f : 5e-2f;
      HalfModel::Scratch scratch;
      nn::Workspace ws;
      float worst = 0.0f;
      for (std::size_t r = 0; r < rows.size(); ++r) {
        std::vector<float> y(static_cast<std::size_t>(h.outputs()));
        h.run(rows[r], y, scratch);
        const std::vector<float> y32 = run_fp32(m, rows[r], ws);
        const std::vector<float> yr = run_fp32(mr, rows[r], ws);
        const float s = scale_of(y32);
        EXPECT_LE(max_diff(y, yr), 2e-5f * scale_of(yr)) << "row " << r << " vs the rounded-weight fp32 model";
        EXPECT_LE(max_diff(y, y32), tol * s) << "row " << r << " vs the fp32 model";
        worst = std::max(worst, max_diff(y, y32) / s);
      }
      RecordProperty(c.name + "_" + to_string(format) + "_worst_rel", std::to_string(worst));
    }
  }
}

// Every SIMD path this CPU has (nn/kernels.h: AVX2, AVX-512, chosen at run time) against the
// scalar loop: only the order of the fp32 sums differs (2e-5 * s). The portable path's run() is the
// scalar loop itself.
TEST(HalfModel, ScalarFallbackEqualsEverySimdPath) {
  std::mt19937_64 rng(12);
  for (const nn::Isa isa : {nn::Isa::portable, nn::Isa::avx2, nn::Isa::avx512}) {
    if (nn::detail::kernels_for(isa) == nullptr) {
      std::cout << "[  SKIPPED ] the " << to_string(isa) << " path: this CPU lacks its instruction set\n";
      continue;
    }
    const nn::detail::ScopedIsa path(isa);
    EXPECT_EQ(HalfModel::simd(), isa != nn::Isa::portable);
    for (const Case& c : cases()) {
      const nn::Model m = make_model(c.spec, rng);
      for (HalfFormat format : {HalfFormat::fp16, HalfFormat::bf16, HalfFormat::int8}) {
        SCOPED_TRACE(c.name + " " + to_string(format) + " " + to_string(isa));
        const HalfModel h(m, format);
        HalfModel::Scratch a, b;
        for (const auto& row : inputs_for(c.spec.inputs, rng)) {
          std::vector<float> y(static_cast<std::size_t>(h.outputs())), ys(y.size());
          h.run(row, y, a);
          h.run_scalar(row, ys, b);
          if (!HalfModel::simd()) {
            EXPECT_EQ(y, ys);
          } else {
            EXPECT_LE(max_diff(y, ys), 2e-5f * scale_of(ys));
          }
        }
      }
    }
  }
}

TEST(HalfModel, OneScratchServesModelsOfDifferentWidths) {
  // A scratch that held a wide layer's values must not leak them into a narrower one's padding.
  std::mt19937_64 rng(13);
  nn::ModelSpec wide;
  wide.width = 300;
  nn::ModelSpec narrow;
  narrow.kind = nn::ModelKind::simple;
  narrow.inputs = 112;
  narrow.outputs = 112;
  narrow.width = 20;
  narrow.blocks = 1;
  const nn::Model mw = make_model(wide, rng), mn = make_model(narrow, rng);
  const HalfModel hw(mw), hn(mn);
  const auto rows = inputs_for(112, rng);
  HalfModel::Scratch shared, fresh;
  std::vector<float> y(112), y_fresh(112), tmp(112);
  for (const auto& row : rows) {
    hw.run(row, tmp, shared);
    hn.run(row, y, shared);
    HalfModel::Scratch f;
    hn.run(row, y_fresh, f);
    EXPECT_EQ(y, y_fresh);
  }
}

TEST(HalfModel, InAndOutMayAliasAndRunRowsRunsEachRow) {
  std::mt19937_64 rng(14);
  const nn::Model m = make_model(nn::ModelSpec{}, rng);
  const HalfModel h(m);
  HalfModel::Scratch s;
  const auto rows = inputs_for(112, rng);
  std::vector<float> all;
  for (const auto& r : rows) all.insert(all.end(), r.begin(), r.end());
  std::vector<float> out(all.size());
  h.run_rows(all, out, s);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    std::vector<float> y(112), inplace = rows[r];
    h.run(rows[r], y, s);
    h.run(inplace, inplace, s);
    EXPECT_EQ(y, std::vector<float>(out.begin() + static_cast<std::ptrdiff_t>(r * 112),
                                    out.begin() + static_cast<std::ptrdiff_t>((r + 1) * 112)));
    EXPECT_EQ(y, inplace);
  }
}

TEST(HalfModel, RejectsBadShapes) {
  std::mt19937_64 rng(15);
  const nn::Model m = make_model(nn::ModelSpec{}, rng);
  const HalfModel h(m);
  HalfModel::Scratch s;
  std::vector<float> in(112), out(112), short_in(111), long_out(113);
  EXPECT_THROW(h.run(short_in, out, s), CheckError);
  EXPECT_THROW(h.run(in, long_out, s), CheckError);
  EXPECT_THROW(h.run_scalar(short_in, out, s), CheckError);
  std::vector<float> rows_in(3 * 112), rows_out(2 * 112), ragged(3 * 112 + 1);
  EXPECT_THROW(h.run_rows(rows_in, rows_out, s), CheckError);
  EXPECT_THROW(h.run_rows(ragged, rows_in, s), CheckError);
  try {
    h.run(short_in, out, s);
  } catch (const CheckError& e) {
    EXPECT_NE(std::string(e.what()).find("in has 111 floats, out 112; the model maps 112 to 112"), std::string::npos) << e.what();
  }

  EXPECT_THROW(HalfModel(nn::Model{}), CheckError);  // no layers

  nn::Model broken;  // Dense 4 -> 5 followed by Dense 6 -> 2: the chain does not connect
  nn::Dense a{4, 5, {}, 0, 20}, b{6, 2, {}, 25, 37};
  broken.layers = {a, b};
  broken.params = nn::Vector::Zero(39);
  try {
    HalfModel bad(broken);
    ADD_FAILURE() << "accepted a broken chain";
  } catch (const CheckError& e) {
    EXPECT_NE(std::string(e.what()).find("layer 1 takes 6 features, the previous gives 5"), std::string::npos) << e.what();
  }

  nn::Model huge = nn::build_model(nn::ModelSpec{});
  huge.params[3] = 1e5f;  // beyond fp16's 65504; fine for bf16
  EXPECT_THROW(HalfModel(huge, HalfFormat::fp16), CheckError);
  EXPECT_NO_THROW(HalfModel(huge, HalfFormat::bf16));
}

TEST(HalfModel, StoresHalfTheBytesOfThePaperNetwork) {
  const nn::Model m = nn::build_model(nn::ModelSpec{});
  const HalfModel h(m);
  // 1000 x 128 + 1000 x 1024 + 112 x 1024 halves (rows padded to 64 bytes).
  EXPECT_EQ(h.weight_bytes(), 2u * (1000u * 128u + 1000u * 1024u + 112u * 1024u));
  EXPECT_LT(static_cast<double>(h.weight_bytes()), 0.53 * 4.0 * static_cast<double>(nn::weight_count(m)));
}

TEST(HalfModel, AlternatingRowOrderGivesIdenticalResults) {
  // Successive runs with one Scratch visit the rows in opposite orders (infer/half_model.h);
  // each row's sum is the same, so the outputs are bit-identical.
  std::mt19937_64 rng(16);
  const nn::Model m = make_model(nn::ModelSpec{}, rng);
  for (HalfFormat format : {HalfFormat::fp16, HalfFormat::bf16, HalfFormat::int8}) {
    const HalfModel h(m, format);
    HalfModel::Scratch s;
    const auto rows = inputs_for(112, rng);
    for (const auto& row : rows) {
      std::vector<float> first(112), second(112), third(112);
      h.run(row, first, s);
      h.run(row, second, s);
      h.run(row, third, s);
      EXPECT_EQ(first, second);
      EXPECT_EQ(first, third);
    }
  }
}

TEST(HalfModelStreaming, Fp16StreamStaysCloseToFp32) {
  posemend::ModelFile mf;
  mf.spec.width = 64;
  mf.spec.seed = 3;
  mf.model = posemend::nn::build_model(mf.spec);
  posemend::nn::Matrix x = posemend::nn::Matrix::Random(112, 64), y = posemend::nn::Matrix::Random(112, 64);
  posemend::nn::fit_zscore(mf.model, x, y);
  const posemend::Denoiser exact(mf, posemend::WeightPrecision::kFp32);
  const posemend::Denoiser half(mf, posemend::WeightPrecision::kFp16);
  ASSERT_EQ(exact.half(), nullptr);
  ASSERT_NE(half.half(), nullptr);
  posemend::StreamDenoiser a(exact, {}), b(half, {});
  std::array<posemend::Vec3, 17> p{}, pa{}, pb{};
  std::array<posemend::Quat, 17> q{}, qa{}, qb{};
  std::array<float, 17> c{};
  c.fill(1.0f);
  double worst = 0;
  for (int f = 0; f < 50; ++f) {
    for (int j = 0; j < 17; ++j) {
      p[static_cast<std::size_t>(j)] = posemend::Vec3(0.1 * j, 1.0 + 0.05 * std::sin(0.1 * f + j), 2.0);
      q[static_cast<std::size_t>(j)] = posemend::Quat::Identity();
    }
    a.push(p.data(), q.data(), c.data(), pa.data(), qa.data());
    b.push(p.data(), q.data(), c.data(), pb.data(), qb.data());
    for (int j = 0; j < 17; ++j) worst = std::max(worst, (pa[static_cast<std::size_t>(j)] - pb[static_cast<std::size_t>(j)]).norm());
  }
  EXPECT_LT(worst, 5e-3) << "metres";
  EXPECT_THROW(posemend::parse_weight_precision("fp8"), std::invalid_argument);
}

}  // namespace test_half_model
