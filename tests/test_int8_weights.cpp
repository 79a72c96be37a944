// int8 weights with per-output-row scales (infer/half_model.h, WeightFormat::int8): the
// quantisation rule, every SIMD kernel path against the portable one, the quantised product
// against the fp32 one within the bound the quantisation allows, the live stream and the
// selection by name (stream --precision int8).
//
// Bounds. u = 2^-24 (fp32 unit roundoff), gamma_k = k u / (1 - k u). For one row of a Dense with
// inputs x_1..x_n, original weights w_j, scale s and int8 values q_j (|w_j - s q_j| <= s / 2 by
// round to nearest), every path computes y~ = fl(s * S~) with S~ an fp32 sum, in some order, of
// the exact products q_j x_j (an int8 widens to fp32 exactly; an FMA rounds once per term):
//  - summation order: |S~ - sum q_j x_j| <= gamma_n sum |q_j x_j| for ANY order (Higham 3.1), and
//    the scale product adds u |s S~|. Two paths therefore differ by at most
//    2 gamma_{n+1} s sum_j |q_j x_j| (plus nothing else: both quantised the same weights).
//  - against the exact fp32-weight product y = sum w_j x_j:
//      |y~ - y| <= |y~ - s sum q_j x_j| + |s sum q_j x_j - y|
//               <= gamma_{n+1} s sum_j |q_j x_j| + (s / 2) sum_j |x_j|.
//    The reference y is computed in double (its own rounding, n 2^-53 sum |w_j x_j|, is far below).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <limits>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "core/text.h"
#include "infer/denoiser.h"
#include "infer/half_model.h"
#include "nn/kernels.h"
#include "nn/model.h"
#include "support/test_support.h"

namespace test_int8_weights {

using namespace posemend;
using nn::Index;

namespace {

constexpr double kU = 0x1p-24;
double gamma(Index k) { return static_cast<double>(k) * kU / (1.0 - static_cast<double>(k) * kU); }

// One Dense (outputs x inputs, identity activation, zero bias): HalfModel's output is the bare
// scaled product, so the per-row bounds above apply directly.
struct OneDense {
  nn::Model model;
  std::vector<float> w;  // row-major: outputs x inputs
  Index inputs, outputs;
};

OneDense one_dense(Index outputs, Index inputs, std::mt19937_64& rng) {
  OneDense d{{}, {}, inputs, outputs};
  nn::Dense dense{inputs, outputs, {nn::ActivationKind::identity, 0.0f}, 0, outputs * inputs};
  d.model.layers = {dense};
  d.model.params = nn::Vector::Zero(dense.parameter_count());
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::uniform_real_distribution<float> row_scale(-3.0f, 1.0f);
  d.w.resize(static_cast<std::size_t>(outputs * inputs));
  for (Index o = 0; o < outputs; ++o) {
    // Rows of very different magnitudes (per-row scales matter), an all-zero row and a row with
    // one large outlier among small weights.
    const float mag = std::pow(10.0f, row_scale(rng));
    for (Index i = 0; i < inputs; ++i) {
      float v = o % 7 == 3 ? 0.0f : mag * g(rng);
      if (o % 7 == 5 && i == inputs / 2) v = 50.0f * mag;
      d.w[static_cast<std::size_t>(o * inputs + i)] = v;
      d.model.params[o + i * outputs] = v;  // column-major weight map
    }
  }
  return d;
}

std::vector<float> random_input(Index n, std::mt19937_64& rng, float spread) {
  std::normal_distribution<float> g(0.0f, spread);
  std::vector<float> x(static_cast<std::size_t>(n));
  for (float& v : x) v = g(rng);
  return x;
}

// Per row: scale s and sum_j |q_j x_j|, from the rule itself (quantise_int8_row).
struct RowTerms {
  std::vector<double> scale, abs_qx, abs_x, exact;
};

RowTerms row_terms(const OneDense& d, const std::vector<float>& x) {
  RowTerms t;
  std::vector<std::int8_t> q(static_cast<std::size_t>(d.inputs));
  double abs_x = 0;
  for (float v : x) abs_x += std::abs(static_cast<double>(v));
  for (Index o = 0; o < d.outputs; ++o) {
    const std::span<const float> row(d.w.data() + o * d.inputs, static_cast<std::size_t>(d.inputs));
    const float s = quantise_int8_row(row, q);
    double aqx = 0, exact = 0;
    for (Index i = 0; i < d.inputs; ++i) {
      const auto u = static_cast<std::size_t>(i);
      aqx += std::abs(static_cast<double>(q[u]) * static_cast<double>(x[u]));
      exact += static_cast<double>(row[u]) * static_cast<double>(x[u]);
    }
    t.scale.push_back(s);
    t.abs_qx.push_back(aqx);
    t.abs_x.push_back(abs_x);
    t.exact.push_back(exact);
  }
  return t;
}

// Awkward shapes: row counts around the kernels' 4-row blocks, inputs around the 32-element
// padding (and 1, the narrowest).
const std::vector<std::pair<Index, Index>> kShapes = {{1, 1}, {3, 31}, {4, 32}, {5, 33}, {7, 64}, {9, 100},
                                                      {13, 7}, {33, 129}, {64, 250}, {112, 1000}};

}  // namespace

TEST(Int8Weights, QuantisationFollowsTheRule) {
  const std::vector<float> row = {0.5f, -1.27f, 0.0f, 0.0051f, -0.0049f, 1.0f, 0.6342f};
  std::vector<std::int8_t> q(row.size());
  const float s = quantise_int8_row(row, q);
  EXPECT_FLOAT_EQ(s, 1.27f / 127.0f);  // max |w| / 127
  EXPECT_EQ(q[1], -127);               // the largest weight maps to the end of the range
  EXPECT_EQ(q[2], 0);
  for (std::size_t i = 0; i < row.size(); ++i) {
    // Round to nearest: no other integer is closer (the weights here avoid exact ties).
    const float r = row[i] / s;
    EXPECT_LE(std::abs(r - static_cast<float>(q[i])), 0.5f + 1e-5f) << i;
    EXPECT_LE(std::abs(row[i] - s * static_cast<float>(q[i])), 0.5f * s * (1 + 1e-5f)) << i;
  }
  EXPECT_EQ(q[3], 1);   // 0.51: up
  EXPECT_EQ(q[4], 0);   // 0.49: down
  EXPECT_EQ(q[5], 100);

  const std::vector<float> zero(5, 0.0f);
  std::vector<std::int8_t> qz(5, 9);
  EXPECT_EQ(quantise_int8_row(zero, qz), 0.0f);
  EXPECT_EQ(qz, std::vector<std::int8_t>(5, 0));

  std::vector<float> bad = {1.0f, std::nanf(""), 2.0f};
  std::vector<std::int8_t> qb(3);
  try {
    quantise_int8_row(bad, qb);
    ADD_FAILURE() << "a NaN weight was quantised";
  } catch (const CheckError& e) {
    EXPECT_NE(std::string(e.what()).find("(input 1) is not finite"), std::string::npos) << e.what();
  }
  EXPECT_THROW(quantise_int8_row(row, std::span<std::int8_t>(q.data(), 3)), CheckError);
}

// A non-finite weight in a model is refused at conversion, naming the output row.
TEST(Int8Weights, ModelWithInfiniteWeightIsRefused) {
  std::mt19937_64 rng(1);
  OneDense d = one_dense(6, 10, rng);
  d.model.params[2 + 4 * 6] = std::numeric_limits<float>::infinity();  // output 2, input 4
  try {
    const HalfModel h(d.model, WeightFormat::int8);
    ADD_FAILURE() << "accepted an infinite weight";
  } catch (const CheckError& e) {
    EXPECT_NE(std::string(e.what()).find("(input 4) is not finite: int8 needs finite weights (output 2)"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(HalfModel(d.model, WeightFormat::bf16));  // bf16 keeps infinities, as before
}

// Every SIMD path (AVX2, AVX-512; skipped with a message where the CPU lacks it) against the
// portable path on the same quantised weights: within 2 gamma_{n+1} s sum |q_j x_j| per row.
TEST(Int8Weights, EveryKernelPathMatchesThePortablePath) {
  std::mt19937_64 rng(2);
  int paths = 0;
  for (const nn::Isa isa : {nn::Isa::avx2, nn::Isa::avx512}) {
    const nn::detail::Kernels* k = nn::detail::kernels_for(isa);
    if (k == nullptr) {
      std::cout << "[  SKIPPED ] the int8 " << to_string(isa) << " path: this CPU lacks its instruction set\n";
      continue;
    }
    ASSERT_NE(k->int8_gemv, nullptr) << to_string(isa);
    const nn::detail::ScopedIsa path(isa);
    ASSERT_TRUE(HalfModel::simd());
    ++paths;
    for (const auto& [outputs, inputs] : kShapes) {
      SCOPED_TRACE(std::string(to_string(isa)) + " " + std::to_string(outputs) + "x" + std::to_string(inputs));
      const OneDense d = one_dense(outputs, inputs, rng);
      const HalfModel h(d.model, WeightFormat::int8);
      HalfModel::Scratch a, b;
      for (float spread : {1.0f, 30.0f}) {
        const std::vector<float> x = random_input(inputs, rng, spread);
        const RowTerms t = row_terms(d, x);
        std::vector<float> y(static_cast<std::size_t>(outputs)), ys(y.size()), y_again(y.size());
        h.run(x, y, a);
        h.run(x, y_again, a);  // the reversed row order: the same sums
        h.run_scalar(x, ys, b);
        EXPECT_EQ(y, y_again);
        for (Index o = 0; o < outputs; ++o) {
          const auto u = static_cast<std::size_t>(o);
          EXPECT_LE(std::abs(static_cast<double>(y[u]) - static_cast<double>(ys[u])), 2 * gamma(inputs + 1) * t.scale[u] * t.abs_qx[u]) << "row " << o;
        }
      }
    }
  }
  std::cout << "int8 kernel paths compared with the portable one: " << paths << "\n";
}

// The quantised product on every path (portable included) against the exact product of the
// original weights: within (s / 2) sum |x_j| + gamma_{n+1} s sum |q_j x_j| per row. The error is
// not zero (the weights really were quantised), and the bound is not loose by orders of magnitude.
TEST(Int8Weights, ProductIsWithinTheQuantisationBound) {
  std::mt19937_64 rng(3);
  for (const nn::Isa isa : {nn::Isa::portable, nn::Isa::avx2, nn::Isa::avx512}) {
    if (nn::detail::kernels_for(isa) == nullptr) {
      std::cout << "[  SKIPPED ] the int8 " << to_string(isa) << " path: this CPU lacks its instruction set\n";
      continue;
    }
    const nn::detail::ScopedIsa path(isa);
    double worst_fraction = 0, worst_error = 0;
    for (const auto& [outputs, inputs] : kShapes) {
      SCOPED_TRACE(std::string(to_string(isa)) + " " + std::to_string(outputs) + "x" + std::to_string(inputs));
      const OneDense d = one_dense(outputs, inputs, rng);
      const HalfModel h(d.model, WeightFormat::int8);
      HalfModel::Scratch s;
      const std::vector<float> x = random_input(inputs, rng, 2.0f);
      const RowTerms t = row_terms(d, x);
      std::vector<float> y(static_cast<std::size_t>(outputs));
      h.run(x, y, s);
      for (Index o = 0; o < outputs; ++o) {
        const auto u = static_cast<std::size_t>(o);
        const double err = std::abs(static_cast<double>(y[u]) - t.exact[u]);
        const double bound = 0.5 * t.scale[u] * t.abs_x[u] + gamma(inputs + 1) * t.scale[u] * t.abs_qx[u];
        EXPECT_LE(err, bound) << "row " << o;
        if (t.scale[u] == 0) {
          EXPECT_EQ(y[u], 0.0f) << "an all-zero row gives 0";
        }
        if (bound > 0) worst_fraction = std::max(worst_fraction, err / bound);
        worst_error = std::max(worst_error, err);
      }
    }
    EXPECT_GT(worst_error, 0.0) << "no weight was changed by the quantisation";
    // Random rounding errors add up like a random walk, so the worst row uses a few percent of
    // the worst-case bound; above 1e-3 shows the bound is of the right order.
    EXPECT_GT(worst_fraction, 1e-3) << to_string(isa);
  }
}

TEST(Int8Weights, QuartersTheBytesOfThePaperNetwork) {
  const nn::Model m = nn::build_model(nn::ModelSpec{});
  const HalfModel h(m, WeightFormat::int8), h16(m, WeightFormat::fp16);
  // 1000 x 128 + 1000 x 1024 + 112 x 1024 int8 (rows padded to 32) and one fp32 scale per row.
  EXPECT_EQ(h.weight_bytes(), 1000u * 128u + 1000u * 1024u + 112u * 1024u + 4u * (1000u + 1000u + 112u));
  EXPECT_EQ(h.format(), WeightFormat::int8);
  EXPECT_STREQ(to_string(h.format()), "int8");
  EXPECT_LT(static_cast<double>(h.weight_bytes()), 0.52 * static_cast<double>(h16.weight_bytes()));
}

// The live stream through Denoiser/StreamDenoiser with int8 weights stays near fp32 (the
// tolerance is fp16's 5e-3 m of test_half_model times 4: int8 rounds 2^-8 of a row's largest
// weight where fp16 rounds 2^-11 of each weight).
TEST(Int8Weights, StreamStaysCloseToFp32) {
  ModelFile mf;
  mf.spec.width = 64;
  mf.spec.seed = 3;
  mf.model = nn::build_model(mf.spec);
  nn::Matrix x = nn::Matrix::Random(112, 64), y = nn::Matrix::Random(112, 64);
  nn::fit_zscore(mf.model, x, y);
  const Denoiser exact(mf, WeightPrecision::kFp32);
  const Denoiser q8(mf, parse_weight_precision("int8"));
  const HalfModel* h = q8.half();
  ASSERT_TRUE(h != nullptr && h->format() == WeightFormat::int8);
  StreamDenoiser a(exact, {}), b(q8, {});
  std::array<Vec3, 17> p{}, pa{}, pb{};
  std::array<Quat, 17> q{}, qa{}, qb{};
  std::array<float, 17> c{};
  c.fill(1.0f);
  double worst = 0;
  for (int f = 0; f < 50; ++f) {
    for (int j = 0; j < 17; ++j) {
      p[static_cast<std::size_t>(j)] = Vec3(0.1 * j, 1.0 + 0.05 * std::sin(0.1 * f + j), 2.0);
      q[static_cast<std::size_t>(j)] = Quat::Identity();
    }
    ASSERT_EQ(a.push(p.data(), q.data(), c.data(), pa.data(), qa.data()), StreamPushResult::kOk);
    ASSERT_EQ(b.push(p.data(), q.data(), c.data(), pb.data(), qb.data()), StreamPushResult::kOk);
    for (int j = 0; j < 17; ++j) worst = std::max(worst, (pa[static_cast<std::size_t>(j)] - pb[static_cast<std::size_t>(j)]).norm());
  }
  std::cout << "int8 stream against fp32: " << worst << " m at most\n";
  EXPECT_LT(worst, 2e-2) << "metres";
  EXPECT_GT(worst, 0.0) << "the int8 copy is not used";
}

// WeightUse: kStreaming leaves the batch path in fp32 (the same bits as the fp32 Denoiser);
// kEverywhere runs every row through the int8 copy (the same bits as HalfModel::run per row).
TEST(Int8Weights, WeightUseDecidesWhatTheBatchPathRuns) {
  ModelFile mf;
  mf.spec.width = 64;
  mf.spec.seed = 4;
  mf.model = nn::build_model(mf.spec);
  nn::Matrix x = nn::Matrix::Random(112, 64), y = nn::Matrix::Random(112, 64);
  nn::fit_zscore(mf.model, x, y);
  const Denoiser exact(mf), streaming(mf, WeightPrecision::kInt8), everywhere(mf, WeightPrecision::kInt8, WeightUse::kEverywhere);
  const std::vector<float> rows(x.data(), x.data() + x.size());
  std::vector<float> a(rows.size()), b(rows.size()), c(rows.size()), inplace = rows;
  nn::Workspace ws;
  exact.run_features(rows, a, ws);
  streaming.run_features(rows, b, ws);
  everywhere.run_features(rows, c, ws);
  everywhere.run_features(inplace, inplace, ws);
  EXPECT_EQ(a, b);
  EXPECT_EQ(c, inplace);
  const HalfModel* h = everywhere.half();
  ASSERT_TRUE(h != nullptr);
  HalfModel::Scratch s;
  std::vector<float> one(112);
  float worst = 0;
  for (std::size_t r = 0; r < 64; ++r) {
    h->run(std::span<const float>(rows.data() + r * 112, 112), one, s);
    EXPECT_TRUE(std::equal(one.begin(), one.end(), c.begin() + static_cast<std::ptrdiff_t>(r * 112))) << "row " << r;
    for (std::size_t i = 0; i < 112; ++i) worst = std::max(worst, std::abs(c[r * 112 + i] - a[r * 112 + i]));
  }
  EXPECT_GT(worst, 0.0f) << "the batch path did not run the int8 copy";
}

TEST(Int8Weights, PrecisionNamesAndTheStreamOption) {
  EXPECT_EQ(parse_weight_precision("int8"), WeightPrecision::kInt8);
  EXPECT_STREQ(to_string(WeightPrecision::kInt8), "int8");
  try {
    parse_weight_precision("int4");
    ADD_FAILURE() << "int4 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "precision 'int4', expected fp32, fp16, bf16, int8 or w8a8");
  }
  // posemend stream --precision: a bad name exits 2 naming the option; int8 streams the walk
  // fixture (90 frames, finite) through the shipped model, and not as fp32 does.
  const test::TempDir dir("int8-stream");
  const std::string bin = test::shell_quote(test::posemend_binary());
  const std::string model = " --model " + test::shell_quote(test::source_dir() + "/models/live.pmd");
  const std::string in = " --layout kinect-v2 --filter sg-causal < " + test::shell_quote(test::test_data("walk/walk_kinect_v2.txt"));
  std::string out;
  EXPECT_EQ(test::run_command(bin + " stream" + model + " --precision int4" + in, &out), 2) << out;
  EXPECT_NE(out.find("--precision: precision 'int4', expected fp32, fp16, bf16, int8 or w8a8"), std::string::npos) << out;
  std::string frames[2];
  for (int i = 0; i < 2; ++i) {
    const std::string file = dir.path() + (i == 0 ? "/int8.txt" : "/fp32.txt");
    ASSERT_EQ(test::run_command("{ " + bin + " stream" + model + (i == 0 ? " --precision int8" : "") + in + " > " + test::shell_quote(file) + "; }", &out), 0) << out;
    frames[i] = read_text_file(file);
  }
  EXPECT_EQ(std::count(frames[0].begin(), frames[0].end(), '\n'), 90);
  EXPECT_EQ(frames[0].find("nan"), std::string::npos);
  EXPECT_NE(frames[0], frames[1]) << "--precision int8 gave the fp32 frames";

  // denoise --precision: the same checks on the offline path; evaluate refuses a bad name too.
  const std::string walk = " " + test::shell_quote(test::test_data("walk/walk_kinect_v2.txt")) + " --layout kinect-v2";
  EXPECT_EQ(test::run_command(bin + " denoise" + model + walk + " --precision fp8 --out " + test::shell_quote(dir / "bad.csv"), &out), 2) << out;
  EXPECT_NE(out.find("--precision: precision 'fp8', expected fp32, fp16, bf16, int8 or w8a8"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.csv"));
  std::string denoised[2];
  for (int i = 0; i < 2; ++i) {
    const std::string file = dir / (i == 0 ? "int8.csv" : "fp32.csv");
    ASSERT_EQ(test::run_command(bin + " denoise" + model + walk + (i == 0 ? " --precision int8" : "") + " --out " + test::shell_quote(file), &out), 0) << out;
    denoised[i] = read_text_file(file);
  }
  EXPECT_EQ(denoised[0].find("nan"), std::string::npos);
  EXPECT_NE(denoised[0], denoised[1]) << "denoise --precision int8 gave the fp32 frames";
  EXPECT_EQ(test::run_command(bin + " evaluate --models m.pmd --data d.h5 --precision int4", &out), 2) << out;
  EXPECT_NE(out.find("--precision: precision 'int4'"), std::string::npos) << out;
}

}  // namespace test_int8_weights
