#include <gtest/gtest.h>

#include "core/error.h"
#include "core/text.h"
#include "mocap/fast_sincos.h"
#include "mocap/geometry.h"
#include "mocap/kinect17.h"

namespace test_geometry {

using namespace posemend;

TEST(Geometry, EulerOrderXYZIsZTimesYTimesX) {
  const Vec3 a(0.3, -0.2, 0.7);
  const Mat3 expected = axis_rotation(2, a.z()) * axis_rotation(1, a.y()) * axis_rotation(0, a.x());
  EXPECT_TRUE(euler_applied_in_order(a, "XYZ").isApprox(expected, 1e-14));
  const Mat3 zyx = axis_rotation(0, a.x()) * axis_rotation(1, a.y()) * axis_rotation(2, a.z());
  EXPECT_TRUE(euler_applied_in_order(a, "zyx").isApprox(zyx, 1e-14));
}

TEST(Geometry, ShortestRotationMapsFromOntoTo) {
  const Vec3 from(0.2, -1.0, 0.1), to(0.5, 0.4, -0.9);
  const Quat q = shortest_rotation(from, to);
  EXPECT_GE(q.w(), 0.0);
  EXPECT_LT(angle_between(q * from, to), 1e-12);
  const Quat half = shortest_rotation(Vec3::UnitY(), -Vec3::UnitY());
  EXPECT_LT(angle_between(half * Vec3::UnitY(), -Vec3::UnitY()), 1e-12);
}

TEST(Geometry, MirrorIsAnInvolutionAndConjugatesRotations) {
  const Quat q = Quat(Eigen::AngleAxisd(0.8, Vec3(0.3, 0.5, -0.2).normalized()));
  const Vec3 p(0.3, -0.1, 2.0);
  EXPECT_TRUE(mirror_x(mirror_x(p)).isApprox(p));
  // Mirroring the rotated point equals rotating the mirrored point by the mirrored rotation.
  EXPECT_TRUE(mirror_x(Vec3(q * p)).isApprox(mirror_x(q) * mirror_x(p), 1e-12));
}

TEST(Text, ErrorsReadLikeACompilers) {
  const std::string text = "abc 1.5\n  xyz nan\n";
  TextScanner s(text, "f.txt");
  EXPECT_EQ(s.token().text, "abc");
  EXPECT_DOUBLE_EQ(s.to_double(s.token(), "v"), 1.5);
  s.next_line();
  const Token bad = s.token();
  EXPECT_EQ(bad.line, 2);
  EXPECT_EQ(bad.column, 3);
  try {
    s.to_double(bad, "value");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "f.txt:2:3: error: value: 'xyz' is not a number, expected a finite number");
  }
  try {
    s.to_double(s.token(), "value");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "f.txt:2:7: error: value: 'nan' is not finite, expected a finite number");
  }
}

TEST(Text, BinaryInputIsRejected) {
  const std::string text = std::string("ok\nab\0cd", 8);
  try {
    TextScanner s(text, "b.bin");
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "b.bin:2:3: error: binary data (byte 0x00), expected a text file");
  }
}

TEST(Kinect17, LayoutIsConsistent) {
  EXPECT_EQ(kFeatureCount, 112);
  for (int j = 1; j < kJointCount; ++j) {
    EXPECT_LT(kJointParent[j], j) << "parents come before children";
    const int c = kJointChild[j];
    if (c >= 0) {
      EXPECT_EQ(kJointParent[c], j);
    }
  }
  EXPECT_EQ(joint_index("right_ankle"), kRightAnkle);
  EXPECT_EQ(joint_index("nose"), -1);
}

TEST(FastSinCos, AgreesWithLibm) {
  std::vector<double> x;
  for (int i = -200000; i <= 200000; ++i) x.push_back(i * 1e-4);        // [-20, 20] rad, every 1e-4
  for (int i = 0; i < 1000; ++i) x.push_back(-5e4 + i * 100.0 + 0.123); // large arguments
  for (double v : {0.0, -0.0, M_PI / 4, M_PI / 2, M_PI, 3 * M_PI / 2, 1e-300}) x.push_back(v);
  std::vector<double> s(x.size()), c(x.size());
  sincos_many(x.data(), s.data(), c.data(), x.size());
  double worst = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    worst = std::max(worst, std::abs(s[i] - std::sin(x[i])));
    worst = std::max(worst, std::abs(c[i] - std::cos(x[i])));
  }
  EXPECT_LT(worst, 5e-16);
}

}  // namespace test_geometry
