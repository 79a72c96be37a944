// bf16 mixed-precision products (nn/precision.h, nn/gemm_avx512bf16.cpp) and bf16 training
// (train/trainer.h "precision"). The kernel tests skip with a message on a CPU (or build) without
// AVX512-BF16; the config and validation tests run everywhere.
//
// Tolerance of a bf16 product, derived (u_b = 2^-8: bf16 keeps 8 significand bits, and
// _mm512_cvtne2ps_pbh rounds to nearest, so each input's relative error is at most u_b; u = 2^-24
// is fp32's unit roundoff, gamma_n = n u / (1 - n u)):
//   each operand is rounded once: a^ = a (1 + d_a), b^ = b (1 + d_b), |d_a|, |d_b| <= u_b, so
//     |a^ b^ - a b| <= (2 u_b + u_b^2) |a| |b|;
//   vdpbf16ps forms a^ b^ exactly in fp32 (8 + 8 significand bits < 24) and adds it with one fp32
//     rounding; with alpha's product and beta's FMA a C element sees at most k + 2 roundings, so
//     the fp32 evaluation of sum a^ b^ is within gamma_{k+2} sum |a^| |b^| (Higham, Thm 3.5), and
//     |a^| |b^| <= (1 + u_b)^2 |a| |b|;
//   together, with scale = |alpha| sum_p |op(A)_ip| |op(B)_pj| + |beta C_ij|:
//     |C^_ij - C_ij| <= ((2 u_b + u_b^2) + (1 + u_b)^2 gamma_{k+2}) scale_ij.
// The denormal flushing of vdpbf16ps only touches magnitudes below 2^-126, far below the entries
// here (products of uniform [-1, 1] values). The exact C is computed in double (its own error,
// ~k 2^-53 scale, is negligible against the bound).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "core/error.h"
#include "infer/model_file.h"
#include "nn/cpu_features.h"
#include "nn/kernels.h"
#include "nn/precision.h"
#include "nn/tensor.h"
#include "support/nn_test_support.h"
#include "support/synthetic_prepared.h"
#include "support/test_support.h"
#include "train/trainer.h"

namespace test_nn_bf16 {

namespace {

namespace fs = std::filesystem;
using posemend::InputError;
using posemend::TrainConfig;
using posemend::nn::CpuFeatures;
using posemend::nn::Index;
using posemend::nn::Isa;
using posemend::nn::Matrix;
using posemend::nn::Precision;
using posemend::nn::ScopedPrecision;
using posemend::nn::detail::Kernels;
using posemend::nn::detail::ScopedIsa;

// The AVX-512 table when it has the bf16 product, else nullptr.
const Kernels* bf16_table() {
  const Kernels* k = posemend::nn::detail::kernels_for(Isa::avx512);
  return k != nullptr && k->gemm_bf16 != nullptr ? k : nullptr;
}

std::string no_bf16_reason() {
  const std::string why = posemend::nn::precision_unavailable(Precision::bf16, posemend::nn::cpu_features(), Isa::avx512);
  return "no bf16 products here: " + (why.empty() ? std::string("this build has no AVX-512 path") : why);
}

// The derived bound's factor on scale (see the top of the file).
double bf16_bound_factor(Index k) {
  const double ub = std::ldexp(1.0, -8);
  const double u = std::ldexp(1.0, -24);
  const double n = static_cast<double>(k + 2);
  return 2.0 * ub + ub * ub + (1.0 + ub) * (1.0 + ub) * n * u / (1.0 - n * u);
}

struct Shape {
  Index m, n, k;
  bool ta, tb;
  float alpha, beta;
};

struct Operands {
  Matrix a, b, c0;
};

Operands random_operands(const Shape& s, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Operands o;
  o.a = posemend::test::random_matrix(s.ta ? s.k : s.m, s.ta ? s.m : s.k, rng);
  o.b = posemend::test::random_matrix(s.tb ? s.n : s.k, s.tb ? s.k : s.n, rng);
  o.c0 = posemend::test::random_matrix(s.m, s.n, rng);
  return o;
}

double op_at(const Matrix& x, bool t, Index i, Index j) { return static_cast<double>(t ? x(j, i) : x(i, j)); }

// The largest |got - exact| / (bound factor * scale) over C: <= 1 means within the bound.
double worst_against_bound(const Shape& s, const Operands& o, const Matrix& got) {
  const double factor = bf16_bound_factor(s.k);
  double worst = 0;
  for (Index j = 0; j < s.n; ++j) {
    for (Index i = 0; i < s.m; ++i) {
      double exact = 0, scale = 0;
      for (Index p = 0; p < s.k; ++p) {
        const double prod = op_at(o.a, s.ta, i, p) * op_at(o.b, s.tb, p, j);
        exact += prod;
        scale += std::fabs(prod);
      }
      const double alpha = static_cast<double>(s.alpha), beta = static_cast<double>(s.beta), c0 = static_cast<double>(o.c0(i, j));
      exact = alpha * exact + beta * c0;
      scale = std::fabs(alpha) * scale + std::fabs(beta * c0);
      worst = std::max(worst, std::fabs(static_cast<double>(got(i, j)) - exact) / (factor * scale));
    }
  }
  return worst;
}

// C = alpha op(A) op(B) + beta C0 through nn::gemm in `precision` on the AVX-512 path.
Matrix product(const Shape& s, const Operands& o, Precision precision) {
  const ScopedIsa isa(Isa::avx512);
  const ScopedPrecision scope(precision);
  Matrix c = o.c0;
  posemend::nn::gemm(s.ta, s.tb, s.alpha, o.a, o.b, s.beta, c);
  return c;
}

Matrix direct(const Kernels& k, const Shape& s, const Operands& o, int threads) {
  Matrix c = o.c0;
  k.gemm_bf16(s.ta, s.tb, s.m, s.n, s.k, s.alpha, o.a.data(), o.a.outerStride(), o.b.data(), o.b.outerStride(), s.beta,
              c.data(), c.outerStride(), threads);
  return c;
}

std::string describe(const Shape& s) {
  std::ostringstream out;
  out << s.m << " x " << s.n << " x " << s.k << (s.ta ? " A^T" : " A") << (s.tb ? " B^T" : " B") << " alpha " << s.alpha
      << " beta " << s.beta;
  return out.str();
}

// x rounded to bf16, to nearest with ties to even (finite x), as a float.
float bf16_nearest_even(float x) {
  std::uint32_t u = 0;
  std::memcpy(&u, &x, sizeof u);
  u += 0x7FFFu + ((u >> 16) & 1u);
  u &= 0xFFFF0000u;
  float r = 0;
  std::memcpy(&r, &u, sizeof r);
  return r;
}

// op(X) (rows x cols) stored as X: X itself, or X^T's storage when transposed.
Matrix stored(const Matrix& op, bool transposed) { return transposed ? Matrix(op.transpose()) : op; }

// Random values with exact bf16 ties among them (1 + 2^-8: down to 1; 1 + 3 * 2^-8: up to 1 + 2^-6).
Matrix values_with_ties(Index rows, Index cols, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Matrix v = posemend::test::random_matrix(rows, cols, rng);
  for (Index i = 0; i < v.size(); i += 5) v.data()[i] = (i / 5) % 2 == 0 ? 1.0f + std::ldexp(1.0f, -8) : -(1.0f + 3 * std::ldexp(1.0f, -8));
  return v;
}

TrainConfig small_config(const std::string& precision) {
  nlohmann::json j = nlohmann::json::parse(R"({"model": {"width": 64}, "epochs": 6, "batch_size": 32, "threads": 1,
      "cross_validation": {"folds": 2}, "early_stopping": {"patience": 0}})");
  j["precision"] = precision;
  return TrainConfig::from_json(&j, "small.json");
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

#define TEST_NN_BF16_REQUIRE_KERNEL()                     \
  const Kernels* bf16 = bf16_table();                     \
  if (bf16 == nullptr) GTEST_SKIP() << no_bf16_reason()

// Shapes off every block size: rows (32-row tiles, 16-row halves, 576-row A blocks), columns
// (14-column tiles), odd k (a half-empty last pair) and k over the 768-deep K block (three
// blocks, the last odd); the layers' three transposes (forward A B, dW = dY X^T, dX = W^T dY)
// and the fourth; alpha and beta other than 1 and 0; one column (batch 1).
TEST(Bf16Gemm, MatchesTheExactProductWithinTheBoundOfBf16Rounding) {
  TEST_NN_BF16_REQUIRE_KERNEL();
  const Shape shapes[] = {
      {97, 43, 1537, false, false, 1.0f, 0.0f}, {600, 29, 333, false, true, 1.0f, 0.0f},
      {45, 71, 255, true, false, 1.0f, 1.0f},   {17, 15, 1, false, false, 0.75f, 0.5f},
      {33, 1, 99, false, false, 1.0f, 0.0f},    {61, 37, 777, true, true, -0.5f, 2.0f},
      {1, 30, 31, true, false, 1.0f, 0.0f},     {128, 112, 64, false, true, 1.0f, 0.0f},
  };
  std::uint64_t seed = 1;
  for (const Shape& s : shapes) {
    const Operands o = random_operands(s, seed++);
    const Matrix bf = product(s, o, Precision::bf16);
    const double worst = worst_against_bound(s, o, bf);
    EXPECT_LE(worst, 1.0) << describe(s) << ": error / bound";
    for (const int threads : {1, 2}) EXPECT_EQ(direct(*bf16, s, o, threads), bf) << describe(s) << ", " << threads << " threads";
    // It is a bf16 product, not the fp32 one: with k >= 64 its error is far above fp32's.
    if (s.k >= 64) {
      const Matrix fp = product(s, o, Precision::fp32);
      EXPECT_GT((bf - fp).cwiseAbs().maxCoeff(), 0.0f) << describe(s);
      EXPECT_GT(worst, 10.0 * worst_against_bound(s, o, fp)) << describe(s) << ": bf16 rounds no more than fp32";
    }
  }
}

// Every packing path rounds to nearest even and puts each value where it belongs: with the other
// operand a selection matrix (one 1 per column of op(B), or per row of op(A)), each C entry is one
// rounded input times 1 plus exact zeros, so it must equal the scalar reference bit for bit. k is
// odd (the last pair half empty) and spans more than one 16-pair transpose block.
TEST(Bf16Gemm, RoundsEveryInputToNearestEvenInItsPlace) {
  TEST_NN_BF16_REQUIRE_KERNEL();
  const Index m = 37, n = 29, k = 45;
  for (const bool ta : {false, true}) {
    for (const bool tb : {false, true}) {
      const Matrix va = values_with_ties(m, k, 11), vb = values_with_ties(k, n, 12);
      Matrix pick_b = Matrix::Zero(k, n), pick_a = Matrix::Zero(m, k);
      for (Index j = 0; j < n; ++j) pick_b((j * 7) % k, j) = 1.0f;
      for (Index i = 0; i < m; ++i) pick_a(i, (i * 5) % k) = 1.0f;
      Matrix c1(m, n), c2(m, n);
      bf16->gemm_bf16(ta, tb, m, n, k, 1.0f, stored(va, ta).data(), ta ? k : m, stored(pick_b, tb).data(), tb ? n : k,
                      0.0f, c1.data(), m, 1);
      bf16->gemm_bf16(ta, tb, m, n, k, 1.0f, stored(pick_a, ta).data(), ta ? k : m, stored(vb, tb).data(), tb ? n : k,
                      0.0f, c2.data(), m, 1);
      for (Index j = 0; j < n; ++j) {
        for (Index i = 0; i < m; ++i) {
          ASSERT_EQ(c1(i, j), bf16_nearest_even(va(i, (j * 7) % k))) << "A, ta " << ta << " tb " << tb << " at " << i << ", " << j;
          ASSERT_EQ(c2(i, j), bf16_nearest_even(vb((i * 5) % k, j))) << "B, ta " << ta << " tb " << tb << " at " << i << ", " << j;
        }
      }
    }
  }
}

TEST(Bf16Gemm, IsBitIdenticalAcrossRunsAndThreadCounts) {
  TEST_NN_BF16_REQUIRE_KERNEL();
  for (const Shape& s : {Shape{1000, 256, 1000, false, false, 1.0f, 0.0f}, Shape{1000, 1000, 256, false, true, 1.0f, 0.0f},
                         Shape{112, 1024, 1000, true, false, 1.0f, 1.0f}}) {
    const Operands o = random_operands(s, 7);
    const Matrix first = direct(*bf16, s, o, 2);
    for (int run = 0; run < 3; ++run) EXPECT_EQ(direct(*bf16, s, o, 2), first) << describe(s) << ", run " << run;
    EXPECT_EQ(direct(*bf16, s, o, 1), first) << describe(s) << ": 1 thread against 2";
    posemend::test::with_threads(2, [&] { EXPECT_EQ(product(s, o, Precision::bf16), first) << describe(s) << ": nn::gemm"; });
  }
}

TEST(Bf16Gemm, ScopedPrecisionRestoresFp32AndRefusesAPathWithoutBf16) {
  EXPECT_EQ(posemend::nn::product_precision(), Precision::fp32);
  if (bf16_table() != nullptr) {
    {
      const ScopedIsa isa(Isa::avx512);
      const ScopedPrecision scope(Precision::bf16);
      EXPECT_EQ(posemend::nn::product_precision(), Precision::bf16);
    }
    EXPECT_EQ(posemend::nn::product_precision(), Precision::fp32);
  }
  // The portable path has no bf16 product on any CPU: asking for it is an error, not fp32.
  const ScopedIsa portable(Isa::portable);
  try {
    const ScopedPrecision scope(Precision::bf16);
    ADD_FAILURE() << "bf16 on the portable path was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bf16 products need"), std::string::npos) << e.what();
  }
  EXPECT_EQ(posemend::nn::product_precision(), Precision::fp32);
}

TEST(Bf16Precision, UnavailableNamesTheMissingFeatureOrPath) {
  CpuFeatures without;
  without.avx2_fma = without.avx512 = true;
  without.model = "Fake CPU 9000";
  const std::string why = posemend::nn::precision_unavailable(Precision::bf16, without, Isa::avx512);
  EXPECT_NE(why.find("AVX512-BF16"), std::string::npos) << why;
  EXPECT_NE(why.find("Fake CPU 9000"), std::string::npos) << why;
  CpuFeatures with = without;
  with.avx512_bf16 = true;
  EXPECT_EQ(posemend::nn::precision_unavailable(Precision::bf16, with, Isa::avx512), "");
  EXPECT_NE(posemend::nn::precision_unavailable(Precision::bf16, with, Isa::avx2).find("avx512 path"), std::string::npos);
  EXPECT_EQ(posemend::nn::precision_unavailable(Precision::fp32, without, Isa::portable), "");
}

TEST(Bf16TrainConfig, PrecisionIsReadRecordedAndAnUnknownValueIsALocatedError) {
  EXPECT_EQ(TrainConfig::from_json(nullptr, "-").precision, Precision::fp32);
  EXPECT_EQ(TrainConfig::from_json(nullptr, "-").resolved["precision"], "fp32");
  const TrainConfig bf = small_config("bf16");
  EXPECT_EQ(bf.precision, Precision::bf16);
  EXPECT_EQ(bf.resolved["precision"], "bf16");
  try {
    small_config("fp16");
    ADD_FAILURE() << "precision fp16 was accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("small.json"), std::string::npos) << what;
    EXPECT_NE(what.find("/precision"), std::string::npos) << what;
    EXPECT_NE(what.find("fp16"), std::string::npos) << what;
  }
}

TEST(Bf16TrainConfig, Bf16WithoutTheCpuFeatureIsALocatedError) {
  const TrainConfig bf = small_config("bf16");
  CpuFeatures without;
  without.avx2_fma = without.avx512 = true;
  try {
    posemend::check_precision(bf, without, Isa::avx512);
    ADD_FAILURE() << "bf16 without AVX512-BF16 was accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("small.json"), std::string::npos) << what;
    EXPECT_NE(what.find("/precision"), std::string::npos) << what;
    EXPECT_NE(what.find("AVX512-BF16"), std::string::npos) << what;
  }
  CpuFeatures with = without;
  with.avx512_bf16 = true;
  EXPECT_NO_THROW(posemend::check_precision(bf, with, Isa::avx512));
  EXPECT_NO_THROW(posemend::check_precision(small_config("fp32"), without, Isa::portable));
  // Where this machine cannot run bf16, train_model refuses before writing anything.
  if (bf16_table() == nullptr || posemend::nn::active_isa() != Isa::avx512) {
    const std::string dir = posemend::test::temp_dir("bf16_refused");
    try {
      posemend::train_model(bf, dir + "/none.h5", dir + "/run", false, false);
      ADD_FAILURE() << "train_model ran bf16 on a machine without it";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("/precision"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(dir + "/run"));
    fs::remove_all(dir);
  }
}

// The same short training (synthetic data, 2 folds, 6 epochs) in fp32 and bf16: the folds'
// validation MAE (computed in fp32) within 3% of each other; the precision is in the model file
// and the log.
TEST(Bf16Train, ReachesTheValidationMaeOfFp32AndRecordsItsPrecision) {
  TEST_NN_BF16_REQUIRE_KERNEL();
  (void)bf16;
  if (posemend::nn::active_isa() != Isa::avx512) GTEST_SKIP() << "POSEMEND_ISA caps the path below avx512";
  const std::string dir = posemend::test::temp_dir("bf16_train");
  posemend::test::write_synthetic_prepared(dir + "/synthetic.h5");
  const posemend::TrainSummary fp = posemend::train_model(small_config("fp32"), dir + "/synthetic.h5", dir + "/fp32", false, false);
  const posemend::TrainSummary bf = posemend::train_model(small_config("bf16"), dir + "/synthetic.h5", dir + "/bf16", false, false);
  ASSERT_EQ(fp.folds.size(), bf.folds.size());
  EXPECT_NEAR(bf.cv_mean, fp.cv_mean, 0.03 * fp.cv_mean) << "fp32 " << fp.cv_mean << ", bf16 " << bf.cv_mean;
  const posemend::ModelFile m = posemend::load_model(dir + "/bf16/model.h5");
  EXPECT_EQ(m.training["config"]["precision"], "bf16");
  EXPECT_LT(m.metrics.back().train_loss, m.metrics.front().train_loss) << "bf16 training learns";
  EXPECT_NE(read_text(dir + "/bf16/train.log").find("precision bf16"), std::string::npos);
  // Not the fp32 run under another name: the weights differ.
  EXPECT_NE(posemend::load_model(dir + "/fp32/model.h5").model.params, m.model.params);
  fs::remove_all(dir);
}

#undef TEST_NN_BF16_REQUIRE_KERNEL

}  // namespace test_nn_bf16
