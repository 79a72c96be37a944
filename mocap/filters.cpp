#include "mocap/filters.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "core/error.h"

namespace posemend {

namespace {

std::size_t uz(int v) { return static_cast<std::size_t>(v); }

void check_joints(int joints, const char* who) {
  if (joints < 1) {
    throw std::invalid_argument(std::string(who) + ": joints must be >= 1, got " + std::to_string(joints));
  }
}

void check_frame(int joints, std::span<const double> xyz, std::span<const std::uint8_t> valid,
                 std::span<double> out_xyz, std::span<std::uint8_t> out_valid) {
  POSEMEND_CHECK(xyz.size() == uz(joints) * 3 && out_xyz.size() == uz(joints) * 3 && valid.size() == uz(joints) &&
                     out_valid.size() == uz(joints),
                 "filter push: frames hold joints x 3 points and joints validity flags");
}

// The joint's mask, and its point finite (see the header: non-finite points are invalid).
bool usable(std::span<const double> xyz, std::span<const std::uint8_t> valid, std::size_t j) {
  return valid[j] != 0 && std::isfinite(xyz[3 * j]) && std::isfinite(xyz[3 * j + 1]) && std::isfinite(xyz[3 * j + 2]);
}

Vec3 load(std::span<const double> xyz, std::size_t j) { return {xyz[3 * j], xyz[3 * j + 1], xyz[3 * j + 2]}; }

void store(std::span<double> xyz, std::size_t j, const Vec3& p) {
  xyz[3 * j] = p.x();
  xyz[3 * j + 1] = p.y();
  xyz[3 * j + 2] = p.z();
}

// The one interpolation formula, shared by the offline and streaming versions (bit-identical).
Vec3 lerp_frames(const Vec3& a, long fa, const Vec3& b, long fb, long f) {
  const double t = static_cast<double>(f - fa) / static_cast<double>(fb - fa);
  return a + t * (b - a);
}

// Runs a streaming filter with push(xyz, valid, out_xyz, out_valid) over a sequence.
template <typename Filter>
PointSequence run_causal(Filter& filter, const PointSequence& in) {
  PointSequence out;
  out.resize(in.frames, in.joints);
  const std::size_t n = uz(in.joints);
  for (int f = 0; f < in.frames; ++f) {
    filter.push(in.frame_xyz(f), in.frame_valid(f), std::span<double>(out.xyz).subspan(uz(f) * n * 3, n * 3),
                std::span<std::uint8_t>(out.valid).subspan(uz(f) * n, n));
  }
  return out;
}

void check_sequence(const PointSequence& s) {
  POSEMEND_CHECK(s.frames >= 0 && s.joints >= 1 && s.xyz.size() == uz(s.frames) * uz(s.joints) * 3 &&
                     s.valid.size() == uz(s.frames) * uz(s.joints),
                 "PointSequence: arrays must hold frames x joints (x 3) entries");
}

}  // namespace

// ---------------------------------------------------------------------------------------------

void PointSequence::resize(int frame_count, int joint_count) {
  frames = frame_count;
  joints = joint_count;
  xyz.assign(uz(frame_count) * uz(joint_count) * 3, 0.0);
  valid.assign(uz(frame_count) * uz(joint_count), 1);
}

Vec3 PointSequence::point(int frame, int joint) const {
  const std::size_t i = at(frame, joint) * 3;
  return {xyz[i], xyz[i + 1], xyz[i + 2]};
}

void PointSequence::set_point(int frame, int joint, const Vec3& p) {
  const std::size_t i = at(frame, joint) * 3;
  xyz[i] = p.x();
  xyz[i + 1] = p.y();
  xyz[i + 2] = p.z();
}

std::span<const double> PointSequence::frame_xyz(int frame) const {
  return std::span<const double>(xyz).subspan(uz(frame) * uz(joints) * 3, uz(joints) * 3);
}

std::span<const std::uint8_t> PointSequence::frame_valid(int frame) const {
  return std::span<const std::uint8_t>(valid).subspan(uz(frame) * uz(joints), uz(joints));
}

PointSequence points_from_pose(const PoseSequence& pose) {
  PointSequence s;
  s.resize(pose.frames, kJointCount);
  for (int f = 0; f < pose.frames; ++f) {
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
      s.set_point(f, j, pose.position_m[i]);
      s.valid[s.at(f, j)] = pose.confidence[i] > 0.0f ? 1 : 0;
    }
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// (a) hold last

HoldLastFilter::HoldLastFilter(int joints) : joints_(joints) {
  check_joints(joints, "HoldLastFilter");
  reset();
}

void HoldLastFilter::reset() {
  last_.assign(uz(joints_) * 3, 0.0);
  have_.assign(uz(joints_), 0);
}

void HoldLastFilter::push(std::span<const double> xyz, std::span<const std::uint8_t> valid,
                          std::span<double> out_xyz, std::span<std::uint8_t> out_valid) {
  check_frame(joints_, xyz, valid, out_xyz, out_valid);
  for (std::size_t j = 0; j < uz(joints_); ++j) {
    if (usable(xyz, valid, j)) {
      for (std::size_t c = 0; c < 3; ++c) last_[3 * j + c] = out_xyz[3 * j + c] = xyz[3 * j + c];
      have_[j] = 1;
      out_valid[j] = 1;
    } else if (have_[j] != 0) {
      for (std::size_t c = 0; c < 3; ++c) out_xyz[3 * j + c] = last_[3 * j + c];
      out_valid[j] = 1;
    } else {
      for (std::size_t c = 0; c < 3; ++c) out_xyz[3 * j + c] = xyz[3 * j + c];
      out_valid[j] = 0;
    }
  }
}

PointSequence hold_last(const PointSequence& in) {
  check_sequence(in);
  HoldLastFilter filter(in.joints);
  return run_causal(filter, in);
}

HoldBoneFilter::HoldBoneFilter(std::vector<int> parents) : parents_(std::move(parents)) {
  check_joints(static_cast<int>(parents_.size()), "HoldBoneFilter");
  for (std::size_t j = 0; j < parents_.size(); ++j)
    POSEMEND_CHECK(parents_[j] >= -1 && parents_[j] < static_cast<int>(j),
                   "HoldBoneFilter: the parent of joint " + std::to_string(j) + " is " + std::to_string(parents_[j]) + ", expected -1 or below it");
  reset();
}

void HoldBoneFilter::reset() {
  offset_.assign(parents_.size() * 3, 0.0);
  have_.assign(parents_.size(), 0);
}

void HoldBoneFilter::push(std::span<const double> xyz, std::span<const std::uint8_t> valid, std::span<double> out_xyz,
                          std::span<std::uint8_t> out_valid) {
  check_frame(static_cast<int>(parents_.size()), xyz, valid, out_xyz, out_valid);
  for (std::size_t j = 0; j < parents_.size(); ++j) {
    const int p = parents_[j];
    // The parent's output of this frame (already written: p < j); the origin for a root.
    const auto base = [&](std::size_t c) { return p < 0 ? 0.0 : out_xyz[3 * uz(p) + c]; };
    if (usable(xyz, valid, j)) {
      for (std::size_t c = 0; c < 3; ++c) {
        out_xyz[3 * j + c] = xyz[3 * j + c];
        offset_[3 * j + c] = xyz[3 * j + c] - base(c);
      }
      have_[j] = 1;
      out_valid[j] = 1;
    } else if (have_[j] != 0) {
      for (std::size_t c = 0; c < 3; ++c) out_xyz[3 * j + c] = base(c) + offset_[3 * j + c];
      out_valid[j] = 1;
    } else {
      for (std::size_t c = 0; c < 3; ++c) out_xyz[3 * j + c] = xyz[3 * j + c];
      out_valid[j] = 0;
    }
  }
}

PointSequence hold_last_bone(const PointSequence& in, std::vector<int> parents) {
  check_sequence(in);
  POSEMEND_CHECK(static_cast<int>(parents.size()) == in.joints, "hold_last_bone: one parent per joint");
  HoldBoneFilter filter(std::move(parents));
  return run_causal(filter, in);
}

std::vector<int> kinect17_parents() { return {kJointParent.begin(), kJointParent.end()}; }

// ---------------------------------------------------------------------------------------------
// (b) interpolation

PointSequence interpolate_gaps(const PointSequence& in) {
  check_sequence(in);
  PointSequence out = in;
  for (int j = 0; j < in.joints; ++j) {
    int prev = -1;  // last valid frame seen
    for (int f = 0; f <= in.frames; ++f) {
      const bool is_valid = f < in.frames && usable(in.frame_xyz(f), in.frame_valid(f), uz(j));
      if (f < in.frames && !is_valid) continue;
      // [prev + 1, f - 1] is a gap (maybe empty); f == frames marks the end of the sequence.
      const bool have_next = f < in.frames;
      if (prev >= 0 || have_next) {
        for (int g = prev + 1; g < f; ++g) {
          Vec3 p;
          if (prev >= 0 && have_next) {
            p = lerp_frames(in.point(prev, j), prev, in.point(f, j), f, g);
          } else {
            p = prev >= 0 ? in.point(prev, j) : in.point(f, j);
          }
          out.set_point(g, j, p);
          out.valid[out.at(g, j)] = 1;
        }
      }
      prev = f;
    }
  }
  return out;
}

GapInterpolator::GapInterpolator(int joints, int max_gap_frames) : joints_(joints), max_gap_(max_gap_frames) {
  check_joints(joints, "GapInterpolator");
  if (max_gap_frames < 0) {
    throw std::invalid_argument("GapInterpolator: max_gap_frames must be >= 0, got " + std::to_string(max_gap_frames));
  }
  reset();
}

void GapInterpolator::reset() {
  pending_.clear();
  next_emit_ = 0;
  state_.assign(uz(joints_), JointState{});
}

bool GapInterpolator::push(std::span<const double> xyz, std::span<const std::uint8_t> valid,
                           std::span<double> out_xyz, std::span<std::uint8_t> out_valid) {
  check_frame(joints_, xyz, valid, out_xyz, out_valid);
  Pending frame{std::vector<double>(xyz.begin(), xyz.end()), std::vector<std::uint8_t>(valid.begin(), valid.end())};
  for (std::size_t j = 0; j < uz(joints_); ++j) frame.valid[j] = usable(xyz, valid, j) ? 1 : 0;
  pending_.push_back(std::move(frame));
  if (pending_.size() <= uz(max_gap_)) return false;
  emit(out_xyz, out_valid);
  return true;
}

bool GapInterpolator::flush(std::span<double> out_xyz, std::span<std::uint8_t> out_valid) {
  POSEMEND_CHECK(out_xyz.size() == uz(joints_) * 3 && out_valid.size() == uz(joints_),
                 "GapInterpolator::flush: output frame has the wrong size");
  if (pending_.empty()) return false;
  emit(out_xyz, out_valid);
  return true;
}

void GapInterpolator::emit(std::span<double> out_xyz, std::span<std::uint8_t> out_valid) {
  const Pending& cur = pending_.front();
  const long e = next_emit_;
  for (std::size_t j = 0; j < uz(joints_); ++j) {
    JointState& s = state_[j];
    const Vec3 raw = load(cur.xyz, j);
    if (cur.valid[j] != 0) {
      store(out_xyz, j, raw);
      out_valid[j] = 1;
      s.have_prev = true;
      s.prev = raw;
      s.prev_frame = e;
      s.mode = Mode::kNone;
      continue;
    }
    if (s.mode == Mode::kNone) {
      // First frame of a gap (or still no valid value at all): look ahead once.
      for (std::size_t k = 1; k < pending_.size(); ++k) {
        if (pending_[k].valid[j] != 0) {
          s.next = load(pending_[k].xyz, j);
          s.next_frame = e + static_cast<long>(k);
          s.mode = s.have_prev ? Mode::kInterpolate : Mode::kHoldNext;
          break;
        }
      }
      // Nothing ahead: hold the previous value for the whole gap; with nothing before either,
      // stay undecided and look again at the next frame.
      if (s.mode == Mode::kNone && s.have_prev) s.mode = Mode::kHoldPrevious;
    }
    switch (s.mode) {
      case Mode::kInterpolate:
        store(out_xyz, j, lerp_frames(s.prev, s.prev_frame, s.next, s.next_frame, e));
        out_valid[j] = 1;
        break;
      case Mode::kHoldPrevious:
        store(out_xyz, j, s.prev);
        out_valid[j] = 1;
        break;
      case Mode::kHoldNext:
        store(out_xyz, j, s.next);
        out_valid[j] = 1;
        break;
      case Mode::kNone:
        store(out_xyz, j, raw);
        out_valid[j] = 0;
        break;
    }
  }
  pending_.pop_front();
  ++next_emit_;
}

// ---------------------------------------------------------------------------------------------
// (c) One Euro

double one_euro_alpha(double cutoff_hz, double rate_hz) {
  const double tau = 1.0 / (2.0 * std::numbers::pi * cutoff_hz);
  const double te = 1.0 / rate_hz;
  return 1.0 / (1.0 + tau / te);
}

void OneEuroParams::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("One Euro: ") + name + " must be finite and > 0, got " + std::to_string(v));
  };
  positive(min_cutoff_hz, "min_cutoff_hz");
  positive(d_cutoff_hz, "d_cutoff_hz");
  if (!(beta >= 0.0) || !std::isfinite(beta))
    throw std::invalid_argument("One Euro: beta must be finite and >= 0, got " + std::to_string(beta));
}

OneEuroFilter::OneEuroFilter(int joints, double rate_hz, OneEuroParams params)
    : joints_(joints), rate_hz_(rate_hz), params_(params), alpha_d_(0.0) {
  check_joints(joints, "OneEuroFilter");
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw std::invalid_argument("OneEuroFilter: rate_hz must be finite and > 0, got " + std::to_string(rate_hz));
  params.validate();
  alpha_d_ = one_euro_alpha(params.d_cutoff_hz, rate_hz);
  reset();
}

void OneEuroFilter::reset() {
  x_hat_.assign(uz(joints_) * 3, 0.0);
  dx_hat_.assign(uz(joints_) * 3, 0.0);
  have_.assign(uz(joints_), 0);
}

void OneEuroFilter::push(std::span<const double> xyz, std::span<const std::uint8_t> valid,
                         std::span<double> out_xyz, std::span<std::uint8_t> out_valid) {
  check_frame(joints_, xyz, valid, out_xyz, out_valid);
  for (std::size_t j = 0; j < uz(joints_); ++j) {
    if (!usable(xyz, valid, j)) {
      have_[j] = 0;  // reset: the next valid sample starts afresh
      for (std::size_t c = 0; c < 3; ++c) out_xyz[3 * j + c] = xyz[3 * j + c];
      out_valid[j] = 0;
      continue;
    }
    out_valid[j] = 1;
    if (have_[j] != 0) {
      // The step into temporaries first: a joint's three coordinates are committed together, or
      // the joint restarts from this sample.
      double x_hat[3], dx_hat[3];
      bool finite = true;
      for (std::size_t c = 0; c < 3; ++c) {
        const std::size_t i = 3 * j + c;
        const double x = xyz[i];
        const double dx = (x - x_hat_[i]) * rate_hz_;
        dx_hat[c] = alpha_d_ * dx + (1.0 - alpha_d_) * dx_hat_[i];
        const double cutoff = params_.min_cutoff_hz + params_.beta * std::abs(dx_hat[c]);
        const double a = one_euro_alpha(cutoff, rate_hz_);
        x_hat[c] = a * x + (1.0 - a) * x_hat_[i];
        finite = finite && std::isfinite(dx_hat[c]) && std::isfinite(x_hat[c]);
      }
      if (finite) {
        for (std::size_t c = 0; c < 3; ++c) {
          x_hat_[3 * j + c] = out_xyz[3 * j + c] = x_hat[c];
          dx_hat_[3 * j + c] = dx_hat[c];
        }
        continue;
      }
      ++non_finite_resets_;
    }
    for (std::size_t c = 0; c < 3; ++c) {
      x_hat_[3 * j + c] = out_xyz[3 * j + c] = xyz[3 * j + c];
      dx_hat_[3 * j + c] = 0.0;
    }
    have_[j] = 1;
  }
}

PointSequence one_euro(const PointSequence& in, double rate_hz, OneEuroParams params) {
  check_sequence(in);
  OneEuroFilter filter(in.joints, rate_hz, params);
  return run_causal(filter, in);
}

// ---------------------------------------------------------------------------------------------
// (d) Kinect SDK Holt filter

KinectHoltFilter::KinectHoltFilter(int joints, KinectSmoothingParams params) : joints_(joints), params_(params) {
  check_joints(joints, "KinectHoltFilter");
  auto in_range = [](double v, double lo, double hi, const char* name) {
    if (!(v >= lo && v <= hi)) {
      throw std::invalid_argument(std::string("KinectHoltFilter: ") + name + " must be in [" + std::to_string(lo) +
                                  ", " + std::to_string(hi) + "], got " + std::to_string(v));
    }
  };
  const double inf = HUGE_VAL;
  in_range(params.smoothing, 0.0, 1.0, "smoothing");
  in_range(params.correction, 0.0, 1.0, "correction");
  in_range(params.prediction, 0.0, inf, "prediction");
  in_range(params.jitter_radius_m, 0.0, inf, "jitter_radius_m");
  in_range(params.max_deviation_radius_m, 0.0, inf, "max_deviation_radius_m");
  // As the SDK sample: a tenth of a millimetre at least, so the jitter blend never divides by 0.
  params_.jitter_radius_m = std::max(1e-4, params_.jitter_radius_m);
  reset();
}

void KinectHoltFilter::reset() { history_.assign(uz(joints_), History{}); }

void KinectHoltFilter::push(std::span<const double> xyz, std::span<const std::uint8_t> valid,
                            std::span<double> out_xyz, std::span<std::uint8_t> out_valid) {
  check_frame(joints_, xyz, valid, out_xyz, out_valid);
  const double smoothing = params_.smoothing;
  const double correction = params_.correction;
  const double jitter = params_.jitter_radius_m;
  const double max_dev = params_.max_deviation_radius_m;
  for (std::size_t j = 0; j < uz(joints_); ++j) {
    History& h = history_[j];
    const Vec3 raw = load(xyz, j);
    // The SDK treats a joint at exactly (0, 0, 0) as not tracked, as well as the mask.
    if (!usable(xyz, valid, j) || (raw.x() == 0.0 && raw.y() == 0.0 && raw.z() == 0.0)) {
      h.frame_count = 0;
      store(out_xyz, j, raw);
      out_valid[j] = 0;
      continue;
    }
    Vec3 filtered;
    Vec3 trend;
    if (h.frame_count == 0) {
      filtered = raw;
      trend = Vec3::Zero();
      h.frame_count = 1;
    } else if (h.frame_count == 1) {
      filtered = 0.5 * (raw + h.raw);
      trend = correction * (filtered - h.filtered) + (1.0 - correction) * h.trend;
      h.frame_count = 2;
    } else {
      // Jitter reduction: a raw point within the radius of the last filtered point is pulled
      // towards it in proportion to how close it is.
      const double d = (raw - h.filtered).norm();
      const Vec3 dejittered = d <= jitter ? Vec3(h.filtered + (d / jitter) * (raw - h.filtered)) : raw;
      filtered = (1.0 - smoothing) * dejittered + smoothing * (h.filtered + h.trend);
      trend = correction * (filtered - h.filtered) + (1.0 - correction) * h.trend;
    }
    Vec3 predicted = filtered + params_.prediction * trend;
    const double dev = (predicted - raw).norm();
    if (dev > max_dev) predicted = raw + (max_dev / dev) * (predicted - raw);
    if (!filtered.allFinite() || !trend.allFinite() || !predicted.allFinite()) {
      // Finite but huge inputs overflowed the recursion: restart the joint from this sample, as
      // after a reset, rather than keep a state that never recovers.
      filtered = predicted = raw;
      trend = Vec3::Zero();
      h.frame_count = 1;
    }
    h.raw = raw;
    h.filtered = filtered;
    h.trend = trend;
    store(out_xyz, j, predicted);
    out_valid[j] = 1;
  }
}

PointSequence kinect_holt(const PointSequence& in, KinectSmoothingParams params) {
  check_sequence(in);
  KinectHoltFilter filter(in.joints, params);
  return run_causal(filter, in);
}

}  // namespace posemend
