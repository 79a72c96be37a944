#include "mocap/kinect17_bvh.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/SVD>

#include "core/error.h"
#include "core/text.h"

namespace posemend {

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// Children of each joint, in joint order.
std::array<std::vector<int>, kJointCount> children_of() {
  std::array<std::vector<int>, kJointCount> c;
  for (int j = 1; j < kJointCount; ++j) c[idx(kJointParent[idx(j)])].push_back(j);
  return c;
}

// The child whose rest direction is the parent's canonical axis (see the header); -1 for the
// waist, whose children all take their measured mean direction.
int primary_child(int joint) { return joint == kWaist ? -1 : kJointChild[idx(joint)]; }

Quat unit(const Quat& q) {
  const double n = q.norm();
  return n > 1e-12 && std::isfinite(n) ? Quat(q.coeffs() / n) : Quat::Identity();
}

// The rotation R minimising sum_i w_i |R a_i - b_i|^2 (Kabsch; a proper rotation).
Mat3 kabsch(const std::vector<Vec3>& a, const std::vector<Vec3>& b, const std::vector<double>& w) {
  Mat3 h = Mat3::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) h += w[i] * a[i] * b[i].transpose();
  const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 u = svd.matrixU(), v = svd.matrixV();
  Mat3 d = Mat3::Identity();
  d(2, 2) = (v * u.transpose()).determinant() < 0 ? -1.0 : 1.0;
  return v * d * u.transpose();
}

// The angle equal to `a` modulo 360 nearest to `previous` (degrees).
double unwrap_deg(double a, double previous) {
  return a + 360.0 * std::round((previous - a) / 360.0);
}

}  // namespace

Vec3 euler_zyx_from_matrix(const Mat3& r) {
  // R = Rz(a) Ry(b) Rx(c): R(2,0) = -sin b, R(1,0) = sin a cos b, R(0,0) = cos a cos b,
  // R(2,1) = cos b sin c, R(2,2) = cos b cos c.
  const double cb = std::hypot(r(0, 0), r(1, 0));
  const double b = std::atan2(-r(2, 0), cb);
  if (cb < 1e-9) {
    // Gimbal lock: only a -/+ c is defined; take c = 0, so R = Rz(a) Ry(b) and R(0,1) = -sin a.
    return {0.0, b, std::atan2(-r(0, 1), r(1, 1))};
  }
  return {std::atan2(r(2, 1), r(2, 2)), b, std::atan2(r(1, 0), r(0, 0))};
}

std::array<double, kJointCount> median_bone_lengths(const PoseSequence& seq) {
  std::array<double, kJointCount> out{};
  std::vector<double> len;
  for (int j = 1; j < kJointCount; ++j) {
    const int p = kJointParent[idx(j)];
    len.clear();
    for (int f = 0; f < seq.frames; ++f) {
      if (seq.confidence[PoseSequence::at(f, j)] <= 0 || seq.confidence[PoseSequence::at(f, p)] <= 0) continue;
      len.push_back((seq.position_m[PoseSequence::at(f, j)] - seq.position_m[PoseSequence::at(f, p)]).norm());
    }
    if (len.empty()) continue;
    const auto mid = len.begin() + static_cast<std::ptrdiff_t>(len.size() / 2);
    std::nth_element(len.begin(), mid, len.end());
    double m = *mid;
    if (len.size() % 2 == 0) m = 0.5 * (m + *std::max_element(len.begin(), mid));
    out[idx(j)] = m;
  }
  return out;
}

namespace {

using RestDirections = std::array<Vec3, kJointCount>;

// Rest directions d_j in the parent's frame: the primary child along the parent's canonical axis,
// the others their mean direction over the frames in the parent's input rotation frame.
RestDirections mean_rest_directions(const PoseSequence& seq) {
  RestDirections rest_dir;
  rest_dir.fill(Vec3::Zero());
  for (int j = 1; j < kJointCount; ++j) {
    const int p = kJointParent[idx(j)];
    if (primary_child(p) == j) {
      rest_dir[idx(j)] = canonical_axis(p);
      continue;
    }
    Vec3 sum = Vec3::Zero();
    for (int f = 0; f < seq.frames; ++f) {
      const Vec3 v = seq.position_m[PoseSequence::at(f, j)] - seq.position_m[PoseSequence::at(f, p)];
      if (v.norm() < 1e-9) continue;
      sum += unit(seq.rotation[PoseSequence::at(f, p)]).conjugate() * v.normalized();
    }
    // Never seen: the joint's own canonical axis (the hips then lie along the legs).
    rest_dir[idx(j)] = sum.norm() > 1e-9 ? Vec3(sum.normalized()) : canonical_axis(j);
  }
  return rest_dir;
}

// Branching joints: the mean directions above are taken in the input rotation's frame, which
// need not turn with the children (a position-derived collar rotation ignores the shoulders),
// and averaging directions that turn shrinks the angles between them. Refine the children's
// rest shape as a generalised Procrustes mean: fit each frame's rotation to the current shape
// (Kabsch), re-average the children's directions in the fitted frames, and fix the gauge: the
// spine child (torso, neck) on +y and the left-right axis in the x-y plane (a T-pose).
void refine_branching_rest_directions(const PoseSequence& seq, RestDirections& rest_dir) {
  for (const int p : {static_cast<int>(kWaist), static_cast<int>(kCollar)}) {
    const int up = p == kWaist ? kTorso : kNeck;
    const int left = p == kWaist ? kLeftHip : kLeftShoulder;
    const int right = p == kWaist ? kRightHip : kRightShoulder;
    const std::array<int, 3> ch = {up, left, right};
    std::vector<Vec3> a(3), b(3);
    std::vector<double> w(3, 1.0);
    for (int iteration = 0; iteration < 4; ++iteration) {
      std::array<Vec3, 3> sum{Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
      for (int f = 0; f < seq.frames; ++f) {
        bool ok = true;
        for (std::size_t i = 0; i < 3; ++i) {
          const Vec3 v = seq.position_m[PoseSequence::at(f, ch[i])] - seq.position_m[PoseSequence::at(f, p)];
          ok = ok && v.norm() > 1e-9;
          a[i] = rest_dir[idx(ch[i])];
          b[i] = ok ? Vec3(v.normalized()) : Vec3::Zero();
        }
        if (!ok) continue;
        const Mat3 g = kabsch(a, b, w);
        for (std::size_t i = 0; i < 3; ++i) sum[i] += g.transpose() * b[i];
      }
      if (sum[0].norm() < 1e-9 || sum[1].norm() < 1e-9 || sum[2].norm() < 1e-9) break;
      const Quat s = shortest_rotation(sum[0], Vec3::UnitY());
      const Vec3 lr = s * (sum[1].normalized() - sum[2].normalized());
      const Quat twist(Eigen::AngleAxisd(std::atan2(lr.z(), lr.x()), Vec3::UnitY()));
      for (std::size_t i = 0; i < 3; ++i) rest_dir[idx(ch[i])] = (twist * s * sum[i]).normalized();
    }
  }
}

// The hierarchy: offsets from the rest directions and bone lengths, ZYX rotation channels (and
// the root's position), end sites on the leaves. Returns the channel count per frame.
int write_hierarchy(const RestDirections& rest_dir, const std::array<double, kJointCount>& bone_length_m, double k,
                    const std::array<std::vector<int>, kJointCount>& children, BvhFile& bvh) {
  int channel = 0;
  for (int j = 0; j < kJointCount; ++j) {
    BvhJoint bj;
    bj.name = std::string(kJointNames[idx(j)]);
    bj.parent = kJointParent[idx(j)];
    bj.offset = j == 0 ? Vec3::Zero() : Vec3(rest_dir[idx(j)] * bone_length_m[idx(j)] * k);
    for (int c = 0; c < 3; ++c)  // rounding residue of the gauge rotations (1e-30) reads badly
      if (std::abs(bj.offset[c]) < 1e-12 * k) bj.offset[c] = 0;
    if (j == 0) bj.channels = {BvhChannel::Xposition, BvhChannel::Yposition, BvhChannel::Zposition};
    bj.channels.insert(bj.channels.end(), {BvhChannel::Zrotation, BvhChannel::Yrotation, BvhChannel::Xrotation});
    if (children[idx(j)].empty()) {
      bj.has_end_site = true;
      bj.end_site_offset = canonical_axis(j) * 0.5 * bone_length_m[idx(j)] * k;
    }
    bj.channel_offset = channel;
    channel += static_cast<int>(bj.channels.size());
    bvh.joints.push_back(std::move(bj));
  }
  return channel;
}

// One frame's global rotations: each joint aims its rest bones at its children's positions (one
// child: the shortest rotation from the input's aim; several: Kabsch, tied to the input rotation
// with a small weight so that collinear targets stay defined), walking down the hierarchy with
// the bones' rest lengths.
std::array<Quat, kJointCount> fit_frame(const Vec3* x, const Quat* r, const RestDirections& rest_dir,
                                        const std::array<double, kJointCount>& bone_length_m,
                                        const std::array<std::vector<int>, kJointCount>& children) {
  std::array<Vec3, kJointCount> fk;
  std::array<Quat, kJointCount> global;
  std::vector<Vec3> a, b;
  std::vector<double> w;
  fk[0] = x[0];
  for (int p = 0; p < kJointCount; ++p) {
    const Quat rp = unit(r[p]);
    const auto& ch = children[idx(p)];
    a.clear();
    b.clear();
    w.clear();
    for (int c : ch) {
      const Vec3 target = x[c] - fk[idx(p)];
      if (bone_length_m[idx(c)] <= 0 || target.norm() < 1e-9) continue;
      a.push_back(rest_dir[idx(c)]);
      b.push_back(target.normalized());
      w.push_back(1.0);
    }
    if (a.empty()) {
      global[idx(p)] = rp;
    } else if (ch.size() == 1) {
      global[idx(p)] = unit(shortest_rotation(rp * a[0], b[0]) * rp);
    } else {
      for (int e = 0; e < 3; ++e) {
        a.push_back(Vec3::Unit(e));
        b.push_back(rp * Vec3::Unit(e));
        w.push_back(1e-6);
      }
      global[idx(p)] = unit(Quat(kabsch(a, b, w)));
    }
    for (int c : ch) fk[idx(c)] = fk[idx(p)] + global[idx(p)] * (rest_dir[idx(c)] * bone_length_m[idx(c)]);
  }
  return global;
}

// What a reader of the file gets: its forward kinematics, and their distance from the input.
void measure_round_trip(const PoseSequence& seq, double k, Kinect17Bvh& out) {
  const SegmentTrack track = bvh_to_segments(out.bvh, 1.0 / k);
  out.fk_position_m.resize(static_cast<std::size_t>(seq.frames) * kJointCount);
  double sum = 0;
  for (int f = 0; f < seq.frames; ++f)
    for (int j = 0; j < kJointCount; ++j) {
      const Vec3 p = track.start_m[track.at(f, j)];
      out.fk_position_m[PoseSequence::at(f, j)] = p;
      const double e = (p - seq.position_m[PoseSequence::at(f, j)]).norm();
      sum += e;
      out.max_error_m = std::max(out.max_error_m, e);
    }
  out.mean_error_m = sum / (static_cast<double>(seq.frames) * kJointCount);
}

}  // namespace

Kinect17Bvh kinect17_to_bvh(const PoseSequence& seq, const Kinect17BvhOptions& options) {
  POSEMEND_CHECK(seq.frames >= 1 && seq.fps > 0, "kinect17_to_bvh needs at least one frame and a frame rate");
  POSEMEND_CHECK(options.units_per_metre > 0, "units_per_metre must be positive");
  POSEMEND_CHECK(seq.position_m.size() == static_cast<std::size_t>(seq.frames) * kJointCount &&
                     seq.rotation.size() == seq.position_m.size() && seq.confidence.size() == seq.position_m.size(),
                 "PoseSequence arrays do not match its frame count");
  const double k = options.units_per_metre;
  const auto children = children_of();
  Kinect17Bvh out;
  out.bone_length_m = median_bone_lengths(seq);
  RestDirections rest_dir = mean_rest_directions(seq);
  refine_branching_rest_directions(seq, rest_dir);

  BvhFile& bvh = out.bvh;
  bvh.frames = seq.frames;
  bvh.frame_time_s = 1.0 / seq.fps;
  const int channel = write_hierarchy(rest_dir, out.bone_length_m, k, children, bvh);
  bvh.values.assign(static_cast<std::size_t>(seq.frames) * static_cast<std::size_t>(channel), 0.0);

  // The motion: local rotations as ZYX Euler angles, unwrapped against the previous frame's.
  std::vector<Vec3> previous_euler(kJointCount, Vec3::Zero());
  for (int f = 0; f < seq.frames; ++f) {
    const Vec3* x = &seq.position_m[PoseSequence::at(f, 0)];
    const std::array<Quat, kJointCount> global = fit_frame(x, &seq.rotation[PoseSequence::at(f, 0)], rest_dir, out.bone_length_m, children);
    double* v = bvh.values.data() + static_cast<std::size_t>(f) * static_cast<std::size_t>(channel);
    v[0] = x[0].x() * k;
    v[1] = x[0].y() * k;
    v[2] = x[0].z() * k;
    for (int j = 0; j < kJointCount; ++j) {
      const int p = kJointParent[idx(j)];
      const Quat local = p < 0 ? global[idx(j)] : Quat(global[idx(p)].conjugate() * global[idx(j)]);
      Vec3 e = euler_zyx_from_matrix(local.normalized().toRotationMatrix()) * kRadToDeg;  // (x, y, z)
      if (f > 0) {
        e.x() = unwrap_deg(e.x(), previous_euler[idx(j)].x());
        e.z() = unwrap_deg(e.z(), previous_euler[idx(j)].z());
      }
      previous_euler[idx(j)] = e;
      double* jv = v + bvh.joints[idx(j)].channel_offset + (j == 0 ? 3 : 0);
      jv[0] = e.z();
      jv[1] = e.y();
      jv[2] = e.x();
    }
  }
  measure_round_trip(seq, k, out);
  return out;
}

}  // namespace posemend
