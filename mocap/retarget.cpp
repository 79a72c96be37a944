#include "mocap/retarget.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/text.h"
#include "mocap/mapping_file.h"

namespace posemend {

SkeletonMapping parse_mapping(std::string_view text, const std::string& file_name) {
  MappingFileReader r(text, file_name, "empty mapping file, expected 'source NAME' and one line per Kinect17 joint");
  TextScanner& s = r.scanner();
  SkeletonMapping m;
  m.file = file_name;
  r.read([&](const Token& first) {
    const int j = r.joint_head(first);
    JointSource& js = m.joints[static_cast<std::size_t>(j)];
    js.where = s.location(first);
    const Token pos = s.token();
    if (pos.empty()) s.fail(pos, "missing position segment, expected JOINT PARENT SEGMENT T ROTATION_SEGMENT AXIS");
    js.position_segment = std::string(pos.text);
    js.t = r.fraction();
    const Token rot = s.token();
    if (rot.empty()) s.fail(rot, "missing rotation segment, expected JOINT PARENT SEGMENT T ROTATION_SEGMENT AXIS");
    js.rotation_segment = std::string(rot.text);
    const Token axis = s.token();
    if (j == kWaist) {
      if (axis.text != "frame") s.fail(axis, "the waist's axis is '" + std::string(axis.text) + "', expected 'frame'");
    } else {
      Vec3 a;
      if (!parse_signed_axis(axis.text, a)) s.fail(axis, "canonical axis '" + std::string(axis.text) + "', expected +x, -x, +y, -y, +z or -z");
      if (!a.isApprox(canonical_axis(j)))
        s.fail(axis, "canonical axis of '" + std::string(first.text) + "' is " + std::string(axis.text) +
                         ", the Kinect17 layout has " + signed_axis_text(canonical_axis(j)));
    }
    r.end_line("the end of the line");
  });
  m.source = r.source();
  return m;
}

SkeletonMapping read_mapping(const std::string& path) {
  const std::string text = read_text_file(path);
  return parse_mapping(text, path);
}

Retargeter::Retargeter(const SkeletonMapping& mapping, const SegmentTrack& structure)
    : segment_count_(structure.segment_count()),
      rest_start_(structure.rest_start_m),
      rest_end_(structure.rest_end_m),
      rest_rotation_(structure.rest_rotation) {
  auto resolve = [&](const std::string& name, const JointSource& js) {
    const int s = structure.find(name);
    if (s < 0)
      throw InputError(js.where, "segment '" + name + "' is not in " + structure.source + ", expected a segment of the source skeleton");
    return s;
  };
  std::array<Vec3, kJointCount> rest_pos{};
  for (int j = 0; j < kJointCount; ++j) {
    const JointSource& js = mapping.joints[static_cast<std::size_t>(j)];
    Resolved& r = joints_[static_cast<std::size_t>(j)];
    r.position_segment = resolve(js.position_segment, js);
    r.t = js.t;
    r.rotation_segment = resolve(js.rotation_segment, js);
    const auto ps = static_cast<std::size_t>(r.position_segment);
    rest_pos[static_cast<std::size_t>(j)] = rest_start_[ps] + r.t * (rest_end_[ps] - rest_start_[ps]);
  }
  for (int j = 1; j < kJointCount; ++j)
    rest_length_m_[static_cast<std::size_t>(j)] =
        (rest_pos[static_cast<std::size_t>(j)] - rest_pos[static_cast<std::size_t>(kJointParent[static_cast<std::size_t>(j)])]).norm();
  for (int j = 0; j < kJointCount; ++j) {
    Resolved& r = joints_[static_cast<std::size_t>(j)];
    const auto rs = static_cast<std::size_t>(r.rotation_segment);
    Quat align = Quat::Identity();
    if (j != kWaist) {
      Vec3 dir = rest_end_[rs] - rest_start_[rs];
      if (dir.norm() < 1e-9) {
        // A zero-length source segment (e.g. a BVH head whose End Site has no offset): align
        // with the bone that leads into the joint instead.
        dir = rest_pos[static_cast<std::size_t>(j)] - rest_pos[static_cast<std::size_t>(kJointParent[static_cast<std::size_t>(j)])];
      }
      align = shortest_rotation(canonical_axis(j), dir);
    }
    r.offset = (rest_rotation_[rs].conjugate() * align).normalized();
  }
}

PoseSequence Retargeter::run(const SegmentTrack& track, const std::string& name) const {
  POSEMEND_CHECK(track.segment_count() == segment_count_, "track has another structure than the retargeter was built for");
  PoseSequence seq;
  seq.name = name;
  seq.fps = track.fps;
  seq.resize(track.frames);
  std::array<Vec3, kJointCount> raw{};
  for (int f = 0; f < track.frames; ++f) {
    Vec3* pos = seq.position_m.data() + PoseSequence::at(f, 0);
    for (int j = 0; j < kJointCount; ++j) {
      const Resolved& r = joints_[static_cast<std::size_t>(j)];
      const std::size_t ps = track.at(f, r.position_segment);
      raw[static_cast<std::size_t>(j)] = track.start_m[ps] + r.t * (track.end_m[ps] - track.start_m[ps]);
      seq.rotation[PoseSequence::at(f, j)] =
          positive_hemisphere((track.rotation[track.at(f, r.rotation_segment)] * r.offset).normalized());
    }
    pos[0] = raw[0];
    for (int j = 1; j < kJointCount; ++j) {  // parents precede children in the layout
      const auto sj = static_cast<std::size_t>(j);
      const auto p = static_cast<std::size_t>(kJointParent[sj]);
      const Vec3 d = raw[sj] - raw[p];
      const double n = d.norm();
      pos[j] = n > 1e-12 ? Vec3(pos[p] + d * (rest_length_m_[sj] / n)) : Vec3(pos[p] + d);
    }
  }
  return seq;
}

PoseSequence Retargeter::rest_pose() const {
  PoseSequence seq;
  seq.name = "rest";
  seq.resize(1);
  for (int j = 0; j < kJointCount; ++j) {
    const Resolved& r = joints_[static_cast<std::size_t>(j)];
    const auto ps = static_cast<std::size_t>(r.position_segment);
    seq.position_m[static_cast<std::size_t>(j)] = rest_start_[ps] + r.t * (rest_end_[ps] - rest_start_[ps]);
    seq.rotation[static_cast<std::size_t>(j)] =
        positive_hemisphere((rest_rotation_[static_cast<std::size_t>(r.rotation_segment)] * r.offset).normalized());
  }
  return seq;
}

void rotations_from_positions(PoseSequence& seq, const std::vector<Vec3>* leaf_targets) {
  for (int f = 0; f < seq.frames; ++f) {
    const Vec3* p = seq.position_m.data() + PoseSequence::at(f, 0);
    Quat* q = seq.rotation.data() + PoseSequence::at(f, 0);
    // Waist: the body frame.
    Vec3 y = p[kTorso] - p[kWaist];
    Vec3 x = p[kLeftHip] - p[kRightHip];
    if (y.norm() > 1e-9 && x.norm() > 1e-9) {
      y.normalize();
      x = (x - x.dot(y) * y);
      if (x.norm() > 1e-9) {
        x.normalize();
        Mat3 r;
        r.col(0) = x;
        r.col(1) = y;
        r.col(2) = x.cross(y);
        q[kWaist] = positive_hemisphere(Quat(r).normalized());
      } else {
        q[kWaist] = Quat::Identity();
      }
    } else {
      q[kWaist] = Quat::Identity();
    }
    for (int j = 1; j < kJointCount; ++j) {
      const int child = kJointChild[static_cast<std::size_t>(j)];
      Vec3 target = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
      if (child >= 0) target = p[child];
      else if (leaf_targets != nullptr) target = (*leaf_targets)[PoseSequence::at(f, j)];
      const Vec3 dir = target - p[j];
      if (target.allFinite() && dir.norm() > 1e-9) {
        q[j] = shortest_rotation(canonical_axis(j), dir);
      } else {
        q[j] = q[kJointParent[static_cast<std::size_t>(j)]];  // parents come first in the layout
      }
    }
  }
}

std::array<double, kJointCount> bone_lengths(const PoseSequence& seq, int frame) {
  std::array<double, kJointCount> len{};
  for (int j = 1; j < kJointCount; ++j)
    len[static_cast<std::size_t>(j)] =
        (seq.position_m[PoseSequence::at(frame, j)] - seq.position_m[PoseSequence::at(frame, kJointParent[static_cast<std::size_t>(j)])]).norm();
  return len;
}

double bone_length_spread_m(const PoseSequence& seq) {
  std::array<double, kJointCount> lo{}, hi{};
  lo.fill(1e300);
  hi.fill(-1e300);
  for (int f = 0; f < seq.frames; ++f) {
    const auto len = bone_lengths(seq, f);
    for (int j = 1; j < kJointCount; ++j) {
      lo[static_cast<std::size_t>(j)] = std::min(lo[static_cast<std::size_t>(j)], len[static_cast<std::size_t>(j)]);
      hi[static_cast<std::size_t>(j)] = std::max(hi[static_cast<std::size_t>(j)], len[static_cast<std::size_t>(j)]);
    }
  }
  double spread = 0;
  for (int j = 1; j < kJointCount; ++j) spread = std::max(spread, hi[static_cast<std::size_t>(j)] - lo[static_cast<std::size_t>(j)]);
  return spread;
}

}  // namespace posemend
