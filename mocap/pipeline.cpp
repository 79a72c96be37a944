#include "mocap/pipeline.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "core/error.h"

namespace posemend {

void PipelineSettings::validate() const {
  try {
    kWaistAlignmentNames.name(alignment);
    kScaleModeNames.name(scale);
  } catch (const std::logic_error& e) {
    throw std::invalid_argument(std::string("pipeline settings: ") + e.what());
  }
}

double mean_bone_length(const PoseSequence& seq, int frame) {
  double sum = 0;
  int n = 0;
  for (int j = 1; j < kJointCount; ++j) {
    const int p = kJointParent[static_cast<std::size_t>(j)];
    const std::size_t ij = PoseSequence::at(frame, j), ip = PoseSequence::at(frame, p);
    if (seq.confidence[ij] <= 0 || seq.confidence[ip] <= 0) continue;
    sum += (seq.position_m[ij] - seq.position_m[ip]).norm();
    ++n;
  }
  return n == 0 ? 0.0 : sum / n;
}

Quat heading_of(const Quat& q) {
  const Vec3 f = q * Vec3::UnitZ();
  const double h = std::hypot(f.x(), f.z());
  if (h < 1e-9) return Quat::Identity();
  return Quat(Eigen::AngleAxisd(std::atan2(f.x(), f.z()), Vec3::UnitY()));
}

std::uint16_t encode_frame(const Vec3* position_m, const Quat* rotation, const float* confidence, double scale_m,
                           WaistAlignment alignment, float* out, FrameTransform* transform) {
  FrameTransform t;
  t.waist_position_m = position_m[kWaist];
  const Quat waist = rotation[kWaist].normalized();
  t.waist_rotation = alignment == WaistAlignment::kFull ? waist : heading_of(waist);
  t.waist_residual = positive_hemisphere(t.waist_rotation.conjugate() * waist);
  t.scale_m = scale_m;
  const Quat inverse = t.waist_rotation.conjugate();
  const double inv_scale = scale_m > 0 ? 1.0 / scale_m : 0.0;
  std::uint16_t occluded = 0;
  for (int j = 1; j < kJointCount; ++j) {
    float* o = out + (j - 1) * kFeaturesPerJoint;
    if (confidence != nullptr && confidence[j] <= 0) {
      occluded = static_cast<std::uint16_t>(occluded | (1u << (j - 1)));
      continue;
    }
    const Vec3 p = inverse * (position_m[j] - t.waist_position_m) * inv_scale;
    const Quat q = positive_hemisphere((inverse * rotation[j]).normalized());
    o[0] = static_cast<float>(p.x());
    o[1] = static_cast<float>(p.y());
    o[2] = static_cast<float>(p.z());
    o[3] = static_cast<float>(q.x());
    o[4] = static_cast<float>(q.y());
    o[5] = static_cast<float>(q.z());
    o[6] = static_cast<float>(q.w());
  }
  // The occlusion encoding, after the fact so that it also covers parents encoded earlier.
  for (int j = 1; j < kJointCount; ++j) {
    if ((occluded & (1u << (j - 1))) == 0) continue;
    float* o = out + (j - 1) * kFeaturesPerJoint;
    std::fill(o, o + 6, 0.0f);
    o[6] = 1.0f;
    const int p = kJointParent[static_cast<std::size_t>(j)];
    if (p > 0) {
      float* po = out + (p - 1) * kFeaturesPerJoint;
      std::fill(po + 3, po + 6, 0.0f);
      po[6] = 1.0f;
    }
  }
  if (transform != nullptr) *transform = t;
  return occluded;
}

void decode_frame(const float* features, const FrameTransform& t, Vec3* position_m, Quat* rotation) {
  position_m[kWaist] = t.waist_position_m;
  rotation[kWaist] = positive_hemisphere((t.waist_rotation * t.waist_residual).normalized());
  for (int j = 1; j < kJointCount; ++j) {
    const float* o = features + (j - 1) * kFeaturesPerJoint;
    const Vec3 p(static_cast<double>(o[0]), static_cast<double>(o[1]), static_cast<double>(o[2]));
    position_m[j] = t.waist_position_m + t.waist_rotation * (p * t.scale_m);
    Quat q(static_cast<double>(o[6]), static_cast<double>(o[3]), static_cast<double>(o[4]), static_cast<double>(o[5]));
    const double n = q.norm();
    q = n > 1e-12 ? Quat(q.coeffs() / n) : Quat::Identity();
    rotation[j] = positive_hemisphere((t.waist_rotation * q).normalized());
  }
}

void StreamEncoder::reset() {
  low_.clear();
  high_.clear();
  have_last_ = false;
}

double StreamEncoder::scale_m() const {
  if (low_.empty()) return 0;
  if (low_.size() > high_.size()) return low_.front();
  return 0.5 * (low_.front() + high_.front());
}

std::uint16_t StreamEncoder::push(const Vec3* position_m, const Quat* rotation, const float* confidence, float* out,
                                  FrameTransform* transform) {
  // Per-frame mean bone length over tracked bones, into the running median.
  double sum = 0;
  int n = 0;
  for (int j = 1; j < kJointCount; ++j) {
    const int p = kJointParent[static_cast<std::size_t>(j)];
    if (confidence != nullptr && (confidence[j] <= 0 || confidence[p] <= 0)) continue;
    sum += (position_m[j] - position_m[p]).norm();
    ++n;
  }
  if (n > 0) {
    const double m = sum / n;
    if (low_.empty() || m <= low_.front()) {
      low_.push_back(m);
      std::push_heap(low_.begin(), low_.end());
    } else {
      high_.push_back(m);
      std::push_heap(high_.begin(), high_.end(), std::greater<>());
    }
    if (low_.size() > high_.size() + 1) {
      std::pop_heap(low_.begin(), low_.end());
      high_.push_back(low_.back());
      low_.pop_back();
      std::push_heap(high_.begin(), high_.end(), std::greater<>());
    } else if (high_.size() > low_.size()) {
      std::pop_heap(high_.begin(), high_.end(), std::greater<>());
      low_.push_back(high_.back());
      high_.pop_back();
      std::push_heap(low_.begin(), low_.end());
    }
  }
  FrameTransform t;
  std::uint16_t mask = 0;
  if (confidence != nullptr && confidence[kWaist] <= 0 && have_last_) {
    // No waist this frame: encode against the last known waist.
    std::array<Vec3, kJointCount> p;
    std::array<Quat, kJointCount> q;
    std::copy(position_m, position_m + kJointCount, p.begin());
    std::copy(rotation, rotation + kJointCount, q.begin());
    p[kWaist] = last_.waist_position_m;
    q[kWaist] = last_.waist_rotation * last_.waist_residual;
    mask = encode_frame(p.data(), q.data(), confidence, scale_m(), alignment_, out, &t);
  } else {
    mask = encode_frame(position_m, rotation, confidence, scale_m(), alignment_, out, &t);
  }
  last_ = t;
  have_last_ = true;
  if (transform != nullptr) *transform = t;
  return mask;
}

EncodedSequence encode_sequence(const PoseSequence& seq, const PipelineSettings& settings) {
  EncodedSequence enc;
  enc.frames = seq.frames;
  enc.features.assign(static_cast<std::size_t>(seq.frames) * kFeatureCount, 0.0f);
  enc.transforms.resize(static_cast<std::size_t>(seq.frames));
  enc.occluded.resize(static_cast<std::size_t>(seq.frames));
  if (settings.scale == ScaleMode::kRunningMedian) {
    StreamEncoder stream(settings.alignment);
    for (int f = 0; f < seq.frames; ++f) {
      const std::size_t i = PoseSequence::at(f, 0);
      enc.occluded[static_cast<std::size_t>(f)] =
          stream.push(&seq.position_m[i], &seq.rotation[i], &seq.confidence[i],
                      enc.features.data() + static_cast<std::size_t>(f) * kFeatureCount, &enc.transforms[static_cast<std::size_t>(f)]);
    }
    return enc;
  }
  // The paper: the first frame's mean bone length (the first frame with a tracked bone).
  double scale = 0;
  for (int f = 0; f < seq.frames && scale <= 0; ++f) scale = mean_bone_length(seq, f);
  for (int f = 0; f < seq.frames; ++f) {
    const std::size_t i = PoseSequence::at(f, 0);
    enc.occluded[static_cast<std::size_t>(f)] =
        encode_frame(&seq.position_m[i], &seq.rotation[i], &seq.confidence[i], scale, settings.alignment,
                     enc.features.data() + static_cast<std::size_t>(f) * kFeatureCount, &enc.transforms[static_cast<std::size_t>(f)]);
  }
  return enc;
}

PoseSequence decode_sequence(const EncodedSequence& enc, const std::vector<float>& features, double fps) {
  POSEMEND_CHECK(features.size() == static_cast<std::size_t>(enc.frames) * kFeatureCount, "features do not match the sequence");
  PoseSequence seq;
  seq.fps = fps;
  seq.resize(enc.frames);
  for (int f = 0; f < enc.frames; ++f) {
    const std::size_t i = PoseSequence::at(f, 0);
    decode_frame(features.data() + static_cast<std::size_t>(f) * kFeatureCount, enc.transforms[static_cast<std::size_t>(f)],
                 &seq.position_m[i], &seq.rotation[i]);
  }
  return seq;
}

}  // namespace posemend
