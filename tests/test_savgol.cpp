#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "mocap/geometry.h"
#include "mocap/kinect17.h"
#include "mocap/savgol.h"
#include "support/test_support.h"

namespace test_savgol {

using namespace posemend;

namespace {

// p(t) = sum_j c_j t^j with a fixed set of coefficients, t = frame index shifted so that the
// values stay moderate.
std::vector<double> polynomial(int degree, std::size_t n) {
  std::vector<double> y(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = (static_cast<double>(i) - 7.0) * 0.25;
    double v = 0.0, power = 1.0;
    for (int j = 0; j <= degree; ++j) {
      v += (0.7 - 0.3 * j + 0.05 * j * j) * power;
      power *= t;
    }
    y[i] = v;
  }
  return y;
}

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

double parse_double(const std::string& token) {
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  if (ec != std::errc() || ptr != token.data() + token.size()) {
    throw std::runtime_error("savgol_golden.txt: bad number '" + token + "'");
  }
  return v;
}

}  // namespace

TEST(Savgol, CentredCoefficientsFiveTwo) {
  const std::vector<double> c = savgol_coefficients(5, 2);
  const double expected[5] = {-3.0 / 35, 12.0 / 35, 17.0 / 35, 12.0 / 35, -3.0 / 35};
  ASSERT_EQ(c.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(c[static_cast<std::size_t>(i)], expected[i], 1e-14) << i;
}

TEST(Savgol, CoefficientsSumToOneAndAreSymmetric) {
  for (int m : {3, 7, 11, 31}) {
    for (int n = 0; n < m; n += 2) {
      const std::vector<double> c = savgol_coefficients(m, n);
      double sum = 0.0;
      for (double v : c) sum += v;
      EXPECT_NEAR(sum, 1.0, 1e-12) << m << " " << n;
      // Order 30 on 31 equispaced points is as ill-conditioned as it gets: allow 1e-10.
      for (std::size_t i = 0; i < c.size(); ++i) EXPECT_NEAR(c[i], c[c.size() - 1 - i], 1e-10);
    }
  }
}

TEST(Savgol, PolynomialsOfDegreeUpToOrderPassUnchanged) {
  const std::pair<int, int> cases[] = {{3, 0}, {3, 1}, {3, 2}, {5, 2}, {5, 3}, {7, 2},
                                       {9, 4}, {11, 3}, {15, 6}, {21, 5}};
  for (const auto& [m, n] : cases) {
    const SavitzkyGolay sg(m, n);
    // Lengths: shorter than the window, exactly one window, and long.
    for (std::size_t len : {std::size_t{2}, static_cast<std::size_t>(m), std::size_t{40}}) {
      for (int degree = 0; degree <= n; ++degree) {
        const std::vector<double> y = polynomial(degree, len);
        std::vector<double> out(len);
        sg.filter(y, out, SavgolMode::kCentered);
        EXPECT_LT(max_abs_diff(out, y), 1e-9) << "centred m=" << m << " n=" << n << " deg=" << degree
                                              << " len=" << len;
        sg.filter(y, out, SavgolMode::kCausal);
        // The causal filter's early outputs fit lower orders (fewer samples): a polynomial of
        // degree <= n is still exact once the order reaches its degree, i.e. from sample degree.
        for (std::size_t i = static_cast<std::size_t>(degree); i < len; ++i) {
          EXPECT_NEAR(out[i], y[i], 1e-9) << "causal m=" << m << " n=" << n << " deg=" << degree
                                          << " i=" << i;
        }
      }
    }
  }
}

TEST(Savgol, ShortSequenceIsFittedWithTheOrderItAllows) {
  // 2 samples with order 2: a line through both, so they come back unchanged.
  const std::vector<double> y = {1.0, 3.0};
  std::vector<double> out(2);
  savgol_filter(y, out, 5, 2, SavgolMode::kCentered);
  EXPECT_NEAR(out[0], 1.0, 1e-12);
  EXPECT_NEAR(out[1], 3.0, 1e-12);
  // The causal filter's first output is the first input.
  const std::vector<double> z = {0.3, -1.0, 2.0, 5.0, 4.0, 0.0};
  std::vector<double> zo(z.size());
  savgol_filter(z, zo, 5, 3, SavgolMode::kCausal);
  EXPECT_DOUBLE_EQ(zo[0], 0.3);
}

TEST(Savgol, MatchesScipyGolden) {
  const std::string path = test::test_data("savgol_golden.txt");
  std::ifstream file(path);
  ASSERT_TRUE(file) << "missing " << path;
  std::vector<double> input;
  int cases = 0;
  std::string line;
  while (std::getline(file, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream tokens(line);
    std::string kind;
    tokens >> kind;
    std::vector<std::string> fields;
    for (std::string t; tokens >> t;) fields.push_back(t);
    if (kind == "input") {
      for (const std::string& t : fields) input.push_back(parse_double(t));
      continue;
    }
    ASSERT_EQ(kind, "case");
    ASSERT_FALSE(input.empty());
    ASSERT_EQ(fields.size(), input.size() + 2);
    const int m = static_cast<int>(parse_double(fields[0]));
    const int n = static_cast<int>(parse_double(fields[1]));
    std::vector<double> expected;
    for (std::size_t i = 2; i < fields.size(); ++i) expected.push_back(parse_double(fields[i]));
    std::vector<double> out(input.size());
    savgol_filter(input, out, m, n, SavgolMode::kCentered);
    for (std::size_t i = 0; i < out.size(); ++i) {
      EXPECT_NEAR(out[i], expected[i], 1e-10) << "m=" << m << " n=" << n << " i=" << i;
    }
    ++cases;
  }
  EXPECT_GE(cases, 5);
}

TEST(Savgol, InvalidWindowOrOrderIsRejected) {
  auto message = [](int m, int n) -> std::string {
    try {
      SavitzkyGolay sg(m, n);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message(4, 2).find("window length must be odd and >= 3, got 4"), std::string::npos);
  EXPECT_NE(message(1, 0).find("got 1"), std::string::npos);
  EXPECT_NE(message(-3, 0).find("got -3"), std::string::npos);
  EXPECT_NE(message(5, 5).find("polynomial order must be in [0, window - 1] = [0, 4], got 5"),
            std::string::npos);
  EXPECT_NE(message(5, -1).find("got -1"), std::string::npos);
  EXPECT_THROW(SavgolStream(5, 2, 0), std::invalid_argument);
  std::vector<double> y(10, 0.0), out(10);
  EXPECT_THROW(savgol_filter(y, out, 6, 2, SavgolMode::kCausal), std::invalid_argument);
}

TEST(Savgol, ChannelsAndStreamAgreeWithSingleChannel) {
  const int channels = 3, frames = 23, m = 7, n = 2;
  std::vector<double> series(static_cast<std::size_t>(channels * frames));
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < channels; ++c) {
      series[static_cast<std::size_t>(f * channels + c)] = std::sin(0.3 * f + c) + 0.01 * ((f * 13 + c) % 7);
    }
  }
  const SavitzkyGolay sg(m, n);
  for (SavgolMode mode : {SavgolMode::kCentered, SavgolMode::kCausal}) {
    std::vector<double> multi(series.size());
    sg.filter_channels(series, multi, channels, mode);
    for (int c = 0; c < channels; ++c) {
      std::vector<double> one(static_cast<std::size_t>(frames)), out(one.size());
      for (int f = 0; f < frames; ++f) one[static_cast<std::size_t>(f)] = series[static_cast<std::size_t>(f * channels + c)];
      sg.filter(one, out, mode);
      for (int f = 0; f < frames; ++f) {
        // Bit-identical by construction: every path is the same in-order sum over the same
        // weights, and mocap/savgol.cpp is compiled without contraction (see dot_strided).
        EXPECT_EQ(out[static_cast<std::size_t>(f)], multi[static_cast<std::size_t>(f * channels + c)]);
      }
    }
    if (mode != SavgolMode::kCausal) continue;
    SavgolStream stream(m, n, channels);
    for (int pass = 0; pass < 2; ++pass) {  // the second pass checks reset()
      for (int f = 0; f < frames; ++f) {
        std::vector<double> frame(series.begin() + f * channels, series.begin() + (f + 1) * channels);
        stream.push(frame, frame);  // in place
        for (int c = 0; c < channels; ++c) {
          // The ring buffer sums the same products in the same order: bit-identical too.
          EXPECT_EQ(frame[static_cast<std::size_t>(c)], multi[static_cast<std::size_t>(f * channels + c)]);
        }
      }
      stream.reset();
    }
  }
}

namespace {

// A feature sequence whose rotations turn slowly and whose stored signs flip at random frames.
std::vector<float> feature_track(int frames, bool flip_signs) {
  std::vector<float> x(static_cast<std::size_t>(frames) * kFeatureCount);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < kFeatureJointCount; ++j) {
      float* p = &x[static_cast<std::size_t>(f * kFeatureCount + j * kFeaturesPerJoint)];
      p[0] = static_cast<float>(0.1 * j + 0.01 * f);
      p[1] = static_cast<float>(std::sin(0.2 * f + j));
      p[2] = static_cast<float>(-0.3);
      // Angles near pi so that the qw >= 0 convention itself flips the stored sign.
      const Quat q(Eigen::AngleAxisd(2.9 + 0.04 * f, Vec3(0.3, 1.0, 0.1 * j).normalized()));
      Quat s = positive_hemisphere(q);
      if (flip_signs && ((f * 7 + j) % 3 == 0)) s.coeffs() = -s.coeffs();
      p[3] = static_cast<float>(s.x());
      p[4] = static_cast<float>(s.y());
      p[5] = static_cast<float>(s.z());
      p[6] = static_cast<float>(s.w());
    }
  }
  return x;
}

}  // namespace

TEST(Savgol, FeaturesAreSignContinuousBeforeFilteringAndOnPositiveHemisphereAfter) {
  const int frames = 40;
  const std::vector<float> clean = feature_track(frames, false);
  const std::vector<float> flipped = feature_track(frames, true);
  for (SavgolMode mode : {SavgolMode::kCentered, SavgolMode::kCausal}) {
    std::vector<float> a(clean.size()), b(clean.size());
    savgol_filter_features(clean, a, 9, 2, mode);
    savgol_filter_features(flipped, b, 9, 2, mode);
    for (int f = 0; f < frames; ++f) {
      for (int j = 0; j < kFeatureJointCount; ++j) {
        const std::size_t o = static_cast<std::size_t>(f * kFeatureCount + j * kFeaturesPerJoint);
        const Quat qa = test::quat_of_xyzw(&a[o + 3]);
        const Quat qb = test::quat_of_xyzw(&b[o + 3]);
        EXPECT_GE(qa.w(), 0.0);
        EXPECT_NEAR(qa.norm(), 1.0, 1e-6);
        // Stored signs do not matter, and the smooth rotation track is left (almost) unchanged.
        EXPECT_LT(rotation_angle_between(qa, qb), 1e-5) << f << " " << j;
        const Quat qc = test::quat_of_xyzw(&clean[o + 3]);
        EXPECT_LT(rotation_angle_between(qa, qc), 2e-3) << f << " " << j;
        // The position channels of both tracks are the same numbers through the same kernel.
        for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(a[o + k], b[o + k]);
      }
    }
  }
  // The streaming version gives the causal offline result, frame by frame.
  std::vector<float> offline(flipped.size());
  savgol_filter_features(flipped, offline, 7, 3, SavgolMode::kCausal);
  FeatureSavgolStream stream(7, 3);
  for (int f = 0; f < frames; ++f) {
    std::vector<float> frame(flipped.begin() + f * kFeatureCount, flipped.begin() + (f + 1) * kFeatureCount);
    stream.push(frame, frame);
    for (int i = 0; i < kFeatureCount; ++i) {
      // The same sign correction, the same sums (see ChannelsAndStreamAgreeWithSingleChannel) and
      // the same renormalisation: bit-identical.
      EXPECT_EQ(frame[static_cast<std::size_t>(i)], offline[static_cast<std::size_t>(f * kFeatureCount + i)]);
    }
  }
}

}  // namespace test_savgol
