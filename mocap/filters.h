// Classic real-time joint filters, the baselines the network is compared with. Each works on 3D
// points per joint with a validity mask (occluded / not tracked frames) and comes as a streaming
// object (push one frame, get one filtered frame) plus an offline function over a whole
// PointSequence. Units are whatever the points are in (metres for the Kinect filter's radii).
//
// latency_frames(): the structural delay of a streaming object, i.e. how many frames after frame
// t was pushed its filtered value comes out. Causal filters report 0. The dynamic lag of a
// smoothing filter (the phase lag of a low-pass) is not counted; it is documented per filter.
//
// Two kinds of filters, and their masks:
//  - gap fillers (hold-last, interpolation) fill invalid joints and report them valid in the
//    output mask once they have something to fill with;
//  - smoothers (One Euro, Kinect Holt) reset a joint's state on an invalid frame and pass the
//    invalid frame's input through unchanged with output valid = 0. Chain a gap filler first to
//    smooth through occlusions.
// A point with a non-finite coordinate counts as invalid whatever its mask says, so that no
// filter state ever takes a non-finite value (one bad frame must not poison the frames after it).
#pragma once

#include <cstdint>
#include <deque>
#include <span>
#include <vector>

#include "mocap/geometry.h"
#include "mocap/kinect17.h"

namespace posemend {

// Points of `joints` joints over `frames` frames.
struct PointSequence {
  int frames = 0;
  int joints = 0;
  std::vector<double> xyz;          // frames x joints x 3: element [(f * joints + j) * 3 + c]
  std::vector<std::uint8_t> valid;  // frames x joints: 1 = observed, 0 = occluded / not tracked

  void resize(int frame_count, int joint_count);  // zero points, all valid
  std::size_t at(int frame, int joint) const {
    return static_cast<std::size_t>(frame) * static_cast<std::size_t>(joints) + static_cast<std::size_t>(joint);
  }
  Vec3 point(int frame, int joint) const;
  void set_point(int frame, int joint, const Vec3& p);
  std::span<const double> frame_xyz(int frame) const;    // joints x 3
  std::span<const std::uint8_t> frame_valid(int frame) const;
};

// The 17 joint positions of a PoseSequence (metres); valid = confidence > 0.
PointSequence points_from_pose(const PoseSequence& pose);

// ---------------------------------------------------------------------------------------------
// (a) Hold the last valid value. An invalid joint gets the value of its last valid frame (output
// valid = 1); before its first valid frame it passes through with output valid = 0. Causal,
// latency 0.
class HoldLastFilter {
 public:
  explicit HoldLastFilter(int joints);
  // Requires xyz/out_xyz of joints x 3 and valid/out_valid of joints entries. In and out may alias.
  void push(std::span<const double> xyz, std::span<const std::uint8_t> valid, std::span<double> out_xyz,
            std::span<std::uint8_t> out_valid);
  void reset();
  int latency_frames() const { return 0; }

 private:
  int joints_;
  std::vector<double> last_;        // joints x 3
  std::vector<std::uint8_t> have_;  // joints
};

PointSequence hold_last(const PointSequence& in);

// (a') Hold the last valid bone. An invalid joint keeps the offset from its parent that it had in
// its last valid frame, added to the parent's output of this frame: a hidden wrist follows its
// elbow, a hidden elbow its shoulder (the parent itself may be held). `parents[j]` < j, -1 for a
// root (which is held like hold_last); joints are processed in index order. Before a joint's first
// valid frame it passes through with valid = 0, as in hold_last. Causal, latency 0.
class HoldBoneFilter {
 public:
  explicit HoldBoneFilter(std::vector<int> parents);
  void push(std::span<const double> xyz, std::span<const std::uint8_t> valid, std::span<double> out_xyz,
            std::span<std::uint8_t> out_valid);
  void reset();
  int latency_frames() const { return 0; }

 private:
  std::vector<int> parents_;
  std::vector<double> offset_;      // joints x 3: the last valid offset from the parent's output
  std::vector<std::uint8_t> have_;  // joints
};

PointSequence hold_last_bone(const PointSequence& in, std::vector<int> parents);
// The Kinect17 skeleton's parents (kJointParent) as hold_last_bone takes them.
std::vector<int> kinect17_parents();

// ---------------------------------------------------------------------------------------------
// (b) Linear interpolation over gaps (offline). An invalid run between valid frames a and b gets
// p_a + (f - a) / (b - a) * (p_b - p_a); a leading run takes the first valid value, a trailing
// run the last valid value (edges hold the nearest valid value); a joint never valid passes
// through with valid = 0. Every other output is valid.
PointSequence interpolate_gaps(const PointSequence& in);

// Streaming version with a fixed look-ahead of max_gap_frames (its latency): frame t comes out
// when frame t + max_gap_frames is pushed. A gap of at most max_gap_frames is interpolated
// exactly like interpolate_gaps; a longer interior gap holds the last valid value for its whole
// length (decided at its first frame); a leading gap takes the first valid value once it is
// within the look-ahead (earlier frames stay invalid). After the last push, flush() drains the
// remaining frames (the end of the stream is then known: a trailing gap holds). With
// max_gap_frames >= the sequence length, push + flush gives exactly interpolate_gaps.
class GapInterpolator {
 public:
  GapInterpolator(int joints, int max_gap_frames);  // throws std::invalid_argument if < 0 or joints < 1
  // Pushes one frame; returns true and writes the frame max_gap_frames older when there is one.
  bool push(std::span<const double> xyz, std::span<const std::uint8_t> valid, std::span<double> out_xyz,
            std::span<std::uint8_t> out_valid);
  // Writes the oldest pending frame and returns true; false when none remain.
  bool flush(std::span<double> out_xyz, std::span<std::uint8_t> out_valid);
  void reset();
  int latency_frames() const { return max_gap_; }

 private:
  enum class Mode : std::uint8_t { kNone, kInterpolate, kHoldPrevious, kHoldNext };
  struct JointState {
    bool have_prev = false;
    Vec3 prev = Vec3::Zero();
    long prev_frame = 0;
    Mode mode = Mode::kNone;
    Vec3 next = Vec3::Zero();
    long next_frame = 0;
  };
  struct Pending {
    std::vector<double> xyz;
    std::vector<std::uint8_t> valid;
  };
  void emit(std::span<double> out_xyz, std::span<std::uint8_t> out_valid);

  int joints_;
  int max_gap_;
  std::deque<Pending> pending_;
  long next_emit_ = 0;  // global index of pending_.front()
  std::vector<JointState> state_;
};

// ---------------------------------------------------------------------------------------------
// (c) The One Euro filter (Casiez, Roussel, Vogel, CHI 2012), per coordinate:
//   alpha(fc) = 1 / (1 + tau / Te), tau = 1 / (2 pi fc), Te = 1 / rate_hz
//   dx_t = (x_t - xhat_{t-1}) * rate_hz;  dxhat_t = alpha(d_cutoff) dx_t + (1 - alpha) dxhat_{t-1}
//   fc_t = min_cutoff + beta |dxhat_t|;   xhat_t = alpha(fc_t) x_t + (1 - alpha(fc_t)) xhat_{t-1}
// (the paper's form: the derivative is taken against the previous filtered value). The first
// valid sample after a reset is passed through (xhat = x, dxhat = 0). With beta = 0 it is a
// first-order low-pass with constant alpha(min_cutoff): its step response after k samples is
// 1 - (1 - alpha)^k and its lag on a ramp is (1 - alpha) / alpha frames. Causal, latency 0.
// A step whose state would not be finite (finite but huge inputs overflow the derivative) resets
// that joint instead: the sample passes through as after a reset, and non_finite_resets() counts it.
struct OneEuroParams {
  double min_cutoff_hz = 1.0;  // cutoff at zero speed, > 0
  double beta = 0.0;           // speed coefficient, >= 0 (units: 1 / (unit of x))
  double d_cutoff_hz = 1.0;    // cutoff of the derivative's low-pass, > 0
  // Throws std::invalid_argument naming the first field out of range ("One Euro: beta must be
  // finite and >= 0, got -1").
  void validate() const;
};

// alpha(cutoff) for a frame rate, as above.
double one_euro_alpha(double cutoff_hz, double rate_hz);

class OneEuroFilter {
 public:
  // Throws std::invalid_argument unless rate_hz > 0, cutoffs > 0, beta >= 0, joints >= 1.
  OneEuroFilter(int joints, double rate_hz, OneEuroParams params = {});
  void push(std::span<const double> xyz, std::span<const std::uint8_t> valid, std::span<double> out_xyz,
            std::span<std::uint8_t> out_valid);
  void reset();
  int latency_frames() const { return 0; }
  // Joint steps restarted because their state would have been non-finite, since construction.
  long non_finite_resets() const { return non_finite_resets_; }

 private:
  int joints_;
  double rate_hz_;
  long non_finite_resets_ = 0;
  OneEuroParams params_;
  double alpha_d_;
  std::vector<double> x_hat_;        // joints x 3
  std::vector<double> dx_hat_;       // joints x 3
  std::vector<std::uint8_t> have_;   // joints
};

PointSequence one_euro(const PointSequence& in, double rate_hz, OneEuroParams params = {});

// ---------------------------------------------------------------------------------------------
// (d) The Kinect SDK v1 joint filter (NUI_TRANSFORM_SMOOTH_PARAMETERS; the Holt double
// exponential filter of the "Skeletal Joint Smoothing White Paper" and the SDK's
// KinectJointFilter sample), per joint on the 3D point, one step per frame:
//   jitter:     d = |x - f_{t-1}|; x' = x if d > jitter_radius, else f_{t-1} + (d / r)(x - f_{t-1})
//   smoothing:  f_t = (1 - smoothing) x' + smoothing (f_{t-1} + b_{t-1})
//   trend:      b_t = correction (f_t - f_{t-1}) + (1 - correction) b_{t-1}
//   prediction: y_t = f_t + prediction b_t
//   max dev.:   if |y_t - x| > max_deviation_radius, y_t is pulled onto the sphere of that radius
//               around the raw x (y = x + r_max (y - x) / |y - x|)
// Start-up, as the sample: the first valid frame gives f = x, b = 0 (output x); the second gives
// f = (x + x_prev_raw) / 2 and updates the trend; the recursion above starts at the third.
// Untracked joints: a joint that is invalid in the mask or exactly (0, 0, 0) (the SDK's test)
// resets its history and passes through with output valid = 0. As in the sample the jitter
// radius is clamped to >= 1e-4 m (a tenth of a millimetre) to avoid dividing by zero. (The SDK
// also doubles both radii for "inferred" joints; the mask here is binary, so that is not modelled.)
// Lag: on a ramp the smoothed f_t converges to the raw value (the trend absorbs the velocity),
// and the output leads it by prediction x velocity frames (then the max-deviation clamp
// applies); on a step the filter lags and overshoots according to smoothing and correction.
// Causal, latency 0.
struct KinectSmoothingParams {
  double smoothing = 0.5;               // [0, 1]: 0 = raw data, closer to 1 = smoother
  double correction = 0.5;              // [0, 1]: lower = slower to correct towards the raw data
  double prediction = 0.5;              // >= 0: frames to predict into the future
  double jitter_radius_m = 0.05;        // >= 0: radius of the jitter reduction
  double max_deviation_radius_m = 0.04; // >= 0: how far the output may stray from the raw data

  // The SDK documentation's presets.
  static KinectSmoothingParams sdk_default() { return {}; }
  static KinectSmoothingParams smoothed_with_some_latency() { return {0.5, 0.1, 0.5, 0.1, 0.1}; }
};

class KinectHoltFilter {
 public:
  // Throws std::invalid_argument naming the parameter out of range (or joints < 1).
  explicit KinectHoltFilter(int joints, KinectSmoothingParams params = {});
  void push(std::span<const double> xyz, std::span<const std::uint8_t> valid, std::span<double> out_xyz,
            std::span<std::uint8_t> out_valid);
  void reset();
  int latency_frames() const { return 0; }
  // The parameters in use (jitter_radius_m after the 1e-4 m clamp).
  const KinectSmoothingParams& params() const { return params_; }

 private:
  struct History {
    Vec3 raw = Vec3::Zero();
    Vec3 filtered = Vec3::Zero();
    Vec3 trend = Vec3::Zero();
    int frame_count = 0;
  };
  int joints_;
  KinectSmoothingParams params_;
  std::vector<History> history_;
};

PointSequence kinect_holt(const PointSequence& in, KinectSmoothingParams params = {});

}  // namespace posemend
