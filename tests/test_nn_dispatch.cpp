// Run-time CPU dispatch (nn/cpu_features.h, nn/kernels.h): the detected features against the
// kernel's own view (/proc/cpuinfo), the POSEMEND_ISA cap, and every path this CPU has against
// the portable one. A path the CPU lacks is skipped with a message naming the missing feature.
//
// Tolerances:
//  - elementwise kernels (Adam, bias + activation, activation gradient): bit-identical, by
//    construction (nn/elementwise.inc: the same IEEE operations per element on every path,
//    compiled with -ffp-contract=off);
//  - products: each path's result lies within gamma_{k+2} * scale of the exact one (Higham's
//    bound, as in tests/test_nn_gemm.cpp: scale = |alpha| |op(A)| |op(B)| + |beta C|), so two
//    paths lie within 2 gamma_{k+2} * scale of each other, whatever their order and FMA use.
//
// Under qemu (the Qemu tests below run this binary with `-cpu Haswell` and `-cpu Nehalem`),
// POSEMEND_EXPECT_ISA names the path the emulated CPU must get.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "nn/cpu_features.h"
#include "nn/kernels.h"
#include "nn/tensor.h"
#include "support/sanitizers.h"
#include "support/test_support.h"

namespace test_nn_dispatch {

using namespace posemend::nn;
using detail::Kernels;
using detail::kernels_for;

namespace {

const Isa kSimdPaths[] = {Isa::avx2, Isa::avx512};

std::string missing(Isa isa) {
  return isa == Isa::avx2 ? "AVX2 + FMA + F16C with OS ymm state" : "AVX-512 F/BW/VL/DQ with OS zmm state";
}

// The path's table, or skips the test naming what the CPU lacks.
#define POSEMEND_REQUIRE_PATH(isa, var)                                                                    \
  const Kernels* var = kernels_for(isa);                                                                   \
  if (var == nullptr) GTEST_SKIP() << "this CPU (or build) has no " << to_string(isa) << " path: no " << missing(isa)

std::vector<float> random_floats(std::size_t n, std::uint64_t seed, float lo = -1.0f, float hi = 1.0f) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> d(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = d(rng);
  return v;
}

double gamma_fp32(Index n) {
  const double u = std::ldexp(1.0, -24);
  return static_cast<double>(n) * u / (1.0 - static_cast<double>(n) * u);
}

std::set<std::string> cpuinfo_flags() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("flags", 0) != 0) continue;
    std::istringstream words(line.substr(line.find(':') + 1));
    std::set<std::string> flags;
    for (std::string w; words >> w;) flags.insert(w);
    return flags;
  }
  return {};
}

}  // namespace

TEST(Dispatch, ParsesTheCapAndNamesTheValuesItTakes) {
  EXPECT_EQ(parse_isa("portable"), Isa::portable);
  EXPECT_EQ(parse_isa("avx2"), Isa::avx2);
  EXPECT_EQ(parse_isa("avx512"), Isa::avx512);
  for (const char* bad : {"AVX2", "avx-512", "native", " avx2"}) {
    try {
      parse_isa(bad);
      ADD_FAILURE() << bad << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()),
                "POSEMEND_ISA=" + std::string(bad) + ": unknown instruction set; expected portable, avx2 or avx512");
    }
  }
}

TEST(Dispatch, TheCapLowersButNeverRaisesThePath) {
  EXPECT_EQ(resolve_isa(Isa::avx512, nullptr), Isa::avx512);
  EXPECT_EQ(resolve_isa(Isa::avx512, ""), Isa::avx512);
  EXPECT_EQ(resolve_isa(Isa::avx512, "avx2"), Isa::avx2);
  EXPECT_EQ(resolve_isa(Isa::avx512, "portable"), Isa::portable);
  EXPECT_EQ(resolve_isa(Isa::avx2, "avx512"), Isa::avx2);
  EXPECT_EQ(resolve_isa(Isa::portable, "avx2"), Isa::portable);
  EXPECT_THROW(resolve_isa(Isa::avx2, "sse"), std::invalid_argument);
}

// The process's own path: what the CPU allows, capped by the environment it was started with.
TEST(Dispatch, ThePathInUseIsTheCappedBest) {
  const char* cap = std::getenv("POSEMEND_ISA");
  EXPECT_EQ(active_isa(), resolve_isa(best_isa(cpu_features()), cap));
  EXPECT_EQ(detail::kernels().isa, active_isa());
  if (const char* expected = std::getenv("POSEMEND_EXPECT_ISA")) {
    EXPECT_EQ(std::string(to_string(active_isa())), expected) << describe_cpu();
  }
  EXPECT_NE(describe_cpu().find(std::string("path ") + to_string(active_isa())), std::string::npos);
}

// cpuid as the kernel sees it: /proc/cpuinfo lists a flag only when the kernel supports its
// state, so it is an independent check of the cpuid/xgetbv decoding.
TEST(Dispatch, FeaturesAgreeWithProcCpuinfo) {
  if (std::getenv("POSEMEND_EXPECT_ISA") != nullptr) {
    GTEST_SKIP() << "under qemu-user /proc/cpuinfo describes the host, not the emulated CPU";
  }
  const std::set<std::string> f = cpuinfo_flags();
  if (f.empty()) GTEST_SKIP() << "no /proc/cpuinfo flags line (not Linux, or not x86)";
  if (f.count("sse2") == 0) GTEST_SKIP() << "not an x86 CPU";
  auto has = [&](const char* flag) { return f.count(flag) != 0; };
  const CpuFeatures& c = cpu_features();
  EXPECT_EQ(c.avx2_fma, has("avx") && has("avx2") && has("fma") && has("f16c"));
  EXPECT_EQ(c.avx512, c.avx2_fma && has("avx512f") && has("avx512bw") && has("avx512vl") && has("avx512dq"));
  EXPECT_EQ(c.avx512_bf16, c.avx512 && has("avx512_bf16"));
  EXPECT_EQ(c.avx512_vnni, c.avx512 && has("avx512_vnni"));
  EXPECT_EQ(c.avx_vnni, c.avx2_fma && has("avx_vnni"));
  if (!(has("amx_tile") && has("amx_bf16"))) {
    EXPECT_FALSE(c.amx_bf16);
  }
  std::cout << "[          ] " << describe_cpu() << "\n";
}

TEST(Dispatch, EachPathExistsExactlyWhenTheCpuHasIt) {
  const CpuFeatures& c = cpu_features();
  ASSERT_NE(kernels_for(Isa::portable), nullptr);
  EXPECT_EQ(kernels_for(Isa::avx2) != nullptr, c.avx2_fma);
  EXPECT_EQ(kernels_for(Isa::avx512) != nullptr, c.avx512);
  for (const Isa isa : {Isa::portable, Isa::avx2, Isa::avx512}) {
    const Kernels* k = kernels_for(isa);
    if (k == nullptr) {
      EXPECT_THROW(detail::ScopedIsa{isa}, posemend::CheckError) << to_string(isa);
      continue;
    }
    EXPECT_EQ(k->isa, isa);
    const detail::ScopedIsa scope(isa);
    EXPECT_EQ(&detail::kernels(), k);
  }
  EXPECT_EQ(detail::kernels().isa, active_isa());  // the scope ended
}

namespace {

struct GemmCase {
  bool ta, tb;
  Index m, n, k;
  float alpha, beta;
};

// c = path's product; returns the number of entries farther than 2 gamma_{k+2} scale from the
// portable path's.
void compare_gemm(const Kernels& path, const GemmCase& g, std::uint64_t seed) {
  const Index ar = g.ta ? g.k : g.m, ac = g.ta ? g.m : g.k;
  const Index br = g.tb ? g.n : g.k, bc = g.tb ? g.k : g.n;
  const auto a = random_floats(static_cast<std::size_t>(ar * ac), seed);
  const auto b = random_floats(static_cast<std::size_t>(br * bc), seed + 1);
  const auto c0 = random_floats(static_cast<std::size_t>(g.m * g.n), seed + 2);
  const ConstMatMap am(a.data(), ar, ac), bm(b.data(), br, bc), cm(c0.data(), g.m, g.n);
  const Matrix opa = g.ta ? Matrix(am.transpose()) : Matrix(am);
  const Matrix opb = g.tb ? Matrix(bm.transpose()) : Matrix(bm);
  const Eigen::MatrixXd scale = std::abs(static_cast<double>(g.alpha)) *
                                    (opa.cast<double>().cwiseAbs() * opb.cast<double>().cwiseAbs()) +
                                std::abs(static_cast<double>(g.beta)) * cm.cast<double>().cwiseAbs();
  const Kernels& portable = *kernels_for(Isa::portable);
  auto run = [&](detail::GemmFn eigen, detail::ThreadedGemmFn large) {
    std::vector<float> c = c0;
    if (large != nullptr) {
      large(g.ta, g.tb, g.m, g.n, g.k, g.alpha, a.data(), ar, b.data(), br, g.beta, c.data(), g.m, 2);
    } else {
      eigen(g.ta, g.tb, g.m, g.n, g.k, g.alpha, a.data(), ar, b.data(), br, g.beta, c.data(), g.m);
    }
    return c;
  };
  const std::vector<float> ref = run(portable.gemm_eigen, nullptr);
  std::vector<std::vector<float>> got{run(path.gemm_eigen, nullptr)};
  if (path.gemm_large != nullptr) got.push_back(run(nullptr, path.gemm_large));
  const double tol = 2.0 * gamma_fp32(g.k + 2);
  for (const auto& c : got) {
    Index bad = 0;
    for (Index j = 0; j < g.n; ++j) {
      for (Index i = 0; i < g.m; ++i) {
        const auto e = static_cast<std::size_t>(i + j * g.m);
        const double diff = std::abs(static_cast<double>(c[e]) - static_cast<double>(ref[e]));
        if (!(diff <= tol * scale(i, j) + 1e-30)) ++bad;
      }
    }
    EXPECT_EQ(bad, 0) << to_string(path.isa) << (&c == &got.front() ? " Eigen" : " own kernel") << " m=" << g.m
                      << " n=" << g.n << " k=" << g.k << " ta=" << g.ta << " tb=" << g.tb;
  }
}

}  // namespace

class DispatchPath : public ::testing::TestWithParam<Isa> {};

TEST_P(DispatchPath, ProductsAgreeWithThePortablePathWithinTheRoundingBound) {
  POSEMEND_REQUIRE_PATH(GetParam(), path);
  std::uint64_t seed = 10;
  for (const bool ta : {false, true}) {
    for (const bool tb : {false, true}) {
      compare_gemm(*path, {ta, tb, 100, 64, 385, 1.0f, 0.0f}, seed++);  // two inner blocks, ragged tiles
      compare_gemm(*path, {ta, tb, 33, 1, 200, -0.5f, 0.25f}, seed++);  // a matrix-vector product
      compare_gemm(*path, {ta, tb, 112, 77, 300, 1.0f, 1.0f}, seed++);
    }
  }
  compare_gemm(*path, {false, false, 1000, 64, 1000, 1.0f, 0.0f}, seed++);  // the paper's width
}

TEST_P(DispatchPath, AdamIsBitIdenticalToThePortablePath) {
  POSEMEND_REQUIRE_PATH(GetParam(), path);
  const Kernels& portable = *kernels_for(Isa::portable);
  for (const bool decoupled : {false, true}) {
    const std::size_t n = 16384 + 7;  // a tail after every vector width
    const detail::AdamCoefficients k{0.9f, 0.1f, 0.999f, 0.001f, 1e-8f, 1e-3f, 31.6f, 0.9999f, decoupled};
    const auto g = random_floats(n, 1), p0 = random_floats(n, 2), m0 = random_floats(n, 3);
    const auto v0 = random_floats(n, 4, 0.0f, 1e-3f);
    std::vector<float> p1 = p0, m1 = m0, v1 = v0, p2 = p0, m2 = m0, v2 = v0;
    for (int step = 0; step < 3; ++step) {
      portable.adam(static_cast<Index>(n), p1.data(), g.data(), m1.data(), v1.data(), k);
      path->adam(static_cast<Index>(n), p2.data(), g.data(), m2.data(), v2.data(), k);
    }
    EXPECT_TRUE(p1 == p2 && m1 == m2 && v1 == v2) << "decoupled " << decoupled;
  }
}

TEST_P(DispatchPath, ActivationsAndTheirGradientsAreBitIdenticalToThePortablePath) {
  POSEMEND_REQUIRE_PATH(GetParam(), path);
  const Kernels& portable = *kernels_for(Isa::portable);
  const Index n = 1000 + 3;
  const auto z = random_floats(static_cast<std::size_t>(n), 5), b = random_floats(static_cast<std::size_t>(n), 6);
  const auto s = random_floats(static_cast<std::size_t>(n), 7);
  for (const auto act : {detail::SimpleAct::identity, detail::SimpleAct::relu, detail::SimpleAct::leaky_relu}) {
    for (const bool bias : {false, true}) {
      std::vector<float> y1 = z, y2 = z;
      portable.bias_act(act, 0.1f, y1.data(), bias ? b.data() : nullptr, n);
      path->bias_act(act, 0.1f, y2.data(), bias ? b.data() : nullptr, n);
      EXPECT_TRUE(y1 == y2) << static_cast<int>(act) << " bias " << bias;
      // Gradient into a separate array with the bias gradient, and in place without it.
      std::vector<float> d1(s.size()), d2(s.size()), db1 = b, db2 = b;
      portable.act_grad(act, 0.1f, y1.data(), s.data(), d1.data(), db1.data(), n);
      path->act_grad(act, 0.1f, y1.data(), s.data(), d2.data(), db2.data(), n);
      EXPECT_TRUE(d1 == d2 && db1 == db2) << static_cast<int>(act);
      std::vector<float> i1 = s, i2 = s;
      portable.act_grad(act, 0.1f, y1.data(), i1.data(), i1.data(), nullptr, n);
      path->act_grad(act, 0.1f, y1.data(), i2.data(), i2.data(), nullptr, n);
      EXPECT_TRUE(i1 == i2 && i1 == d1) << static_cast<int>(act) << " in place";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Paths, DispatchPath, ::testing::ValuesIn(kSimdPaths),
                         [](const ::testing::TestParamInfo<Isa>& path) { return std::string(to_string(path.param)); });

// ---------------------------------------------------------------------------------------------
// This binary on emulated CPUs (Debian's qemu-user): a Haswell (AVX2, FMA, F16C, no AVX-512) must
// get the avx2 path and a Nehalem (no AVX at all) the portable one, and every test above must
// pass there, with the w8a8 products' (tests/test_w8a8.cpp: on the Haswell the AVX2 table's is
// vpmaddwd, no VNNI): no instruction of a set the emulated CPU lacks runs (qemu raises SIGILL on one).

namespace {

void run_under_qemu(const char* cpu, const char* expected) {
#ifdef POSEMEND_NATIVE_BUILD
  GTEST_SKIP() << "a -march=native build (POSEMEND_NATIVE=ON) runs on this CPU kind only";
#endif
#if POSEMEND_TEST_ASAN
  GTEST_SKIP() << "ASan's shadow memory does not run under qemu-user";
#endif
  if (std::getenv("POSEMEND_EXPECT_ISA") != nullptr) GTEST_SKIP() << "already under qemu";
  std::string out;
  if (posemend::test::run_command("command -v qemu-x86_64", &out) != 0) {
    GTEST_SKIP() << "qemu-x86_64 not found (Debian: apt-get install qemu-user; scripts/setup.sh installs it)";
  }
  const std::string self = POSEMEND_TEST_BINARY;
  const std::string cmd = "env -u POSEMEND_ISA POSEMEND_EXPECT_ISA=" + std::string(expected) + " qemu-x86_64 -cpu " +
                          cpu + " '" + self + "' --gtest_filter='Dispatch*:Paths/*:W8a8.*' 2>&1";
  const int status = posemend::test::run_command(cmd, &out);
  EXPECT_EQ(status, 0) << cmd << "\n" << out;
  EXPECT_NE(out.find("[  PASSED  ]"), std::string::npos) << out;
  EXPECT_EQ(out.find("[  FAILED  ]"), std::string::npos) << out;
}

}  // namespace

TEST(DispatchQemu, HaswellGetsTheAvx2PathAndPasses) { run_under_qemu("Haswell", "avx2"); }

TEST(DispatchQemu, ACpuWithoutAvxGetsThePortablePathAndPasses) { run_under_qemu("Nehalem", "portable"); }

}  // namespace test_nn_dispatch

#undef POSEMEND_REQUIRE_PATH
