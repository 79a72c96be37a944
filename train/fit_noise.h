// `posemend fit-noise`: the sensor noise model (mocap/sensor_noise.h) fitted to real recordings,
// and the statistics it is fitted to, measured the same way on the real data and on a simulation
// of the fitted model.
//
// What is measured, over frames with a skeleton only (a frame without one ends a segment):
//  - occlusion runs: per joint, maximal runs of frames with confidence 0 inside a segment (a run
//    cut by a segment's end counts as it is seen), pooled over the joints: the run-length
//    histogram 1..15, >= 16 frames;
//  - per-joint rates (share of frames occluded), P(child | parent occluded) along the chain, the
//    share of frames in which a whole limb is occluded, and the co-occlusion matrix
//    P(j occluded | i occluded), summarised by its mean over the pairs with support;
//  - jitter: on tracked joints, the residual x_t - SG(x)_t of a centred Savitzky-Golay filter
//    (window 7, order 2) where all 7 frames are tracked: its RMS per axis per joint, its lag-1
//    and lag-2 autocorrelations, its power in four frequency bands (16-frame windows), and the
//    growth of its variance with depth (camera distance, -z in the internal frame);
//  - bone lengths: the RMS relative deviation of each bone from its median over the segment.
//
// How it is fitted: the occlusion figures directly (rates, couplings, run lengths; the groups'
// patterns from the sets of 2 or 3 chain roots seen in >= 20 frames; the bursts' kinds by EM on
// the sets of the frames with >= 4 occluded joints, a mixture of independent joins), the jitter
// analytically (the AR(2) whose residual has the measured lag-1 and lag-2 autocorrelations, an
// AR(1) when that fits as well, and sigma from the residual's RMS, all through the SG residual
// filter's exact response to the process), the bone-length spread by the jitter's correlation
// between neighbouring joints when the independent jitter spreads the bones more than measured,
// else by bone-length jitter for the excess; then every
// parameter is refined by simulation (the model simulated over the data's own segments,
// `calibration_repeats` times, and the parameters scaled by measured / simulated) so that the
// interactions the closed forms ignore (a child following its parent and being lost on its own,
// merged runs, bone jitter inside the residual) are absorbed. The simulated positions are each
// recording's mean pose held still, so the residual measures the model's noise only; the real
// residual also holds whatever motion the filter does not follow (an upper bound on the jitter).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "mocap/kinect17.h"
#include "mocap/sensor_noise.h"

namespace posemend {

// One real recording as fit-noise reads it.
struct NoiseRecording {
  std::string name;
  PoseSequence sequence;          // Kinect17, internal frame; confidence 0 = not tracked
  std::vector<char> no_skeleton;  // per frame: 1 = no skeleton in the frame (skipped)
};

// Every MSR Action3D file (*_skeleton3D.txt) and Kinect17 CSV (*.csv) in `dir` (not recursive),
// sorted by name. MSR files use `msr_mapping` and `msr_fps`; a CSV's frame rate is its own (or
// `csv_fps` when it does not say), and a CSV frame with all 17 joints at 0 has no skeleton.
// Throws InputError for an unreadable file, a folder without recordings, or mixed frame rates.
std::vector<NoiseRecording> read_noise_recordings(const std::string& dir, const std::string& msr_mapping, double msr_fps = 15.0,
                                                  double csv_fps = 30.0);

inline constexpr int kRunBins = 16;  // run-length histogram: 1..15 frames, then >= 16
inline constexpr int kSpectrumBands = 4;

struct NoiseStatistics {
  double fps = 0;
  long frames = 0, segments = 0;                  // frames with a skeleton, and their segments
  std::array<long, kRunBins> run_histogram{};     // runs by length (pooled over joints)
  long runs = 0, runs_over_15 = 0;
  double mean_run = 0, frame_weighted_run = 0;    // frames; frame-weighted: E[L^2] / E[L]
  double tail_mean_excess = 0;                    // mean length - 16 of the runs >= 16
  std::array<double, kJointCount> rate{};         // share of frames occluded
  std::array<long, kJointCount> occluded_frames{};
  std::array<double, kJointCount> coupling{};     // P(j | parent occluded), 0 where the parent is the waist
  std::array<long, kJointCount> parent_occluded_frames{};
  std::array<double, 4> limb_all{};               // share of frames with all of kSensorLimbs[l] occluded
  std::array<double, 5> per_frame{};              // share of frames with 0, 1, 2, 3, >= 4 occluded joints
  double burst_share = 0;                         // share of frames with >= 4 occluded joints
  std::array<double, kJointCount> burst_joint{};  // P(j occluded | >= 4 joints occluded in the frame)
  std::array<double, 5> root_frames{};            // share of frames with 0, 1, 2, 3, >= 4 chain roots (occluded, parent tracked)
  double root_frames_23_independent = 0;          // what root_frames[2] + [3] would be with each joint a root independently
  std::array<double, kJointCount> group_joint{};  // P(j a chain root | 2 or 3 chain roots in the frame)
  // Frames with 2 or 3 chain roots by their set of roots (bit j - 1 = Kinect17 joint j), as a share
  // of all frames: the patterns the groups are fitted to.
  std::map<std::uint16_t, double> root_sets;
  // Frames with >= 4 occluded joints by their set of occluded joints (bit j - 1 = joint j), as a
  // share of all frames: the bursts' kinds are fitted to them.
  std::map<std::uint16_t, double> burst_sets;
  std::array<std::array<double, kFeatureJointCount>, kFeatureJointCount> cooccurrence{};  // [i][j] = P(j | i), feature joints
  double cooccurrence_mean = 0;                   // mean of P(j | i), i != j, over i occluded >= 100 frames
  std::array<double, kJointCount> jitter_rms_m{}; // SG residual RMS per axis
  std::array<long, kJointCount> jitter_samples{};
  double jitter_lag1 = 0;                         // lag-1 autocorrelation of the residual
  double jitter_lag2 = 0;                         // lag-2 autocorrelation of the residual
  std::array<double, kSpectrumBands> jitter_spectrum{};  // share of residual power per band, 0..Nyquist
  double depth_slope = 0, depth_slope_se = 0;     // relative growth of the jitter std per metre, its std error
  double median_depth_m = 0;
  double bone_length_rel_std = 0;                 // RMS of length / segment median - 1
};

// Measures the statistics above.
NoiseStatistics measure_noise_statistics(const std::vector<NoiseRecording>& recordings);

// The fitted model simulated over the same segments as `recordings` (`repeats` times each, sequence
// keys from `seed`), each recording's mean pose held still, and measured by the same code.
NoiseStatistics simulate_noise_statistics(const std::vector<NoiseRecording>& recordings, const SensorNoiseParams& params,
                                          std::uint64_t seed, int repeats = 1);

struct FitNoiseOptions {
  int refine_iterations = 8;     // simulate-and-rescale rounds
  int calibration_repeats = 4;   // simulated copies of the data per round
  std::uint64_t seed = 20240311;
};

struct NoiseFit {
  SensorNoiseParams params;
  NoiseStatistics measured;      // the real data
  NoiseStatistics simulated;     // the fitted model over as many frames as the data (a fresh seed)
};

NoiseFit fit_sensor_noise(const std::vector<NoiseRecording>& recordings, const FitNoiseOptions& options = {});

// One figure measured and simulated; `checked` figures have the support for a 10% comparison
// (enough runs, frames or samples) and are the ones the floor applies to.
struct NoiseComparison {
  std::string group, name;
  double measured = 0, simulated = 0;
  bool checked = false;
  double relative_error() const;  // |simulated - measured| / |measured|
};
std::vector<NoiseComparison> compare_noise_statistics(const NoiseStatistics& measured, const NoiseStatistics& simulated);

// The side-by-side report fit-noise prints: every figure, its relative error, and a verdict.
std::string format_noise_comparison(const NoiseStatistics& measured, const NoiseStatistics& simulated, const SensorNoiseParams& params);

}  // namespace posemend
