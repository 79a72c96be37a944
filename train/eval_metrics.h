// The one scorer of `posemend evaluate` (train/evaluate.h): the figures of one method's estimate
// on one test noise, against the reference poses. Every protocol (the paper's tables, the
// deployment protocol, the Kinect analogs) scores through these functions.
//
// Rows are frames in time order, grouped in runs ([begin, end) row ranges, each one stretch of
// consecutive frames of one sequence); temporal figures (jitter, gap ages) never cross a run's
// boundary. Masks are per row, bit i = feature joint i = Kinect17 joint i + 1 (the waist, joint
// 0, is never occluded).
//
// Gap age and the doubling length (the honest protocol's measure of how long a method holds up
// inside an occlusion): an occluded joint j at row t of a run has gap age a = t - s + 1, where s
// is the first row of the unbroken stretch of rows of that run, ending at t, in which j is
// occluded (a = 1 on the first occluded frame; a stretch that starts at the run's first row
// counts from there). error_by_age[a - 1] is the mean position error (mm) over all occluded
// (joint, row) pairs of age a, for a = 1..kMaxGapAge (older ones are not binned). The doubling
// length is the smallest age a >= 2 with samples whose error is >= 2 x the error at age 1; it
// is "> A" (doubling_frames = 0) when no binned age reaches it, A being the oldest age with
// samples, and undefined (doubling_frames = -1) without age-1 samples or with zero error there.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "mocap/filters.h"
#include "mocap/kinect17.h"
#include "mocap/savgol.h"

namespace posemend {

inline constexpr double kHistogramBin = 0.005;
inline constexpr int kHistogramBins = 40;
inline constexpr int kMaxGapAge = 30;  // frames
// The paper's test noises (the prepared file's variants), in its tables' column order.
inline constexpr const char* kPaperNoises[] = {"both", "occlusions", "displacements"};

using RowRuns = std::vector<std::pair<std::size_t, std::size_t>>;  // [begin, end) rows, one per run

// World poses of rows x 17 joints (metres; rotations in the aligned convention).
struct WorldPoses {
  std::vector<Vec3> p;
  std::vector<Quat> q;
  bool empty() const { return p.empty(); }
};

// Error of occluded joints by gap age (see the header comment).
struct GapCurve {
  std::vector<double> error_mm;  // kMaxGapAge entries, NaN where count is 0
  std::vector<long> count;       // kMaxGapAge entries
  int doubling_frames = -1;      // > 0: the doubling length; 0: never within the binned ages; -1: undefined
  int max_age = 0;               // oldest binned age with samples
  std::string doubling_text() const;  // "4", "> 12" or "-"
};

// How many samples each mean of a Cell is over (to pool cells of several folds).
struct CellCounts {
  long rows = 0;      // rows (poses): mae, mae_sg, per_joint_mm
  long joints = 0;    // (row, non-waist joint) pairs: mpjpe_mm, rotation_deg, bone_mm
  long occluded = 0;  // occluded pairs among them: mpjpe_occluded_mm (the rest: mpjpe_visible_mm)
  long jitter = 0;    // (row, joint) pairs with both neighbours in the run: jitter_mm
};

// The figures of one method on one test noise. NaN = not measured for this method or protocol.
struct Cell {
  double mae = std::numeric_limits<double>::quiet_NaN();          // mean absolute error over the 112 normalised features (the paper's metric)
  double mae_sg = std::numeric_limits<double>::quiet_NaN();       // the same after the centred Savitzky-Golay filter
  double mpjpe_mm = std::numeric_limits<double>::quiet_NaN();     // mean per-joint position error over the 16 non-waist joints, millimetres
  double mpjpe_occluded_mm = std::numeric_limits<double>::quiet_NaN();  // over occluded (joint, row) pairs only
  double mpjpe_visible_mm = std::numeric_limits<double>::quiet_NaN();   // over the visible ones only
  double rotation_deg = std::numeric_limits<double>::quiet_NaN(); // mean rotation error, degrees
  double bone_mm = std::numeric_limits<double>::quiet_NaN();      // mean absolute bone-length error
  double jitter_mm = std::numeric_limits<double>::quiet_NaN();    // mean acceleration error, mm / frame^2
  std::vector<double> per_joint_mm;  // 16
  std::vector<long> mae_histogram;   // per-pose MAE counts in bins of kHistogramBin (last bin: the rest)
  GapCurve gap;                      // occluded joints' error by gap age (empty when not measured)
  std::string setting;               // the parameters a tuned baseline used on this noise ("" otherwise)
  CellCounts counts;
};

// The figures of several cells pooled as if measured on all their samples at once (means
// weighted by their counts, histograms and gap curves summed, the doubling length recomputed,
// distinct settings joined with "; ").
Cell pool_cells(const std::vector<const Cell*>& cells);

// Position figures of `est` against `clean` (rows x 17 each): MPJPE over all, occluded and
// visible non-waist joints, per joint, bone-length error, jitter, the gap curve, and (when
// `rotations`) the rotation error. Requires masks.size() == rows and runs covering the rows.
void score_positions(const WorldPoses& est, const WorldPoses& clean, std::span<const std::uint16_t> masks, const RowRuns& runs,
                     bool rotations, Cell& c);

// The gap curve alone (score_positions calls it): joint_error_mm holds rows x 16 errors (feature
// joint order), read only where the mask says occluded.
GapCurve gap_curve(std::span<const std::uint16_t> masks, const RowRuns& runs, const std::vector<double>& joint_error_mm);

// The doubling length of a curve (fills doubling_frames and max_age from error_mm and count).
void find_doubling(GapCurve& g);

// Mean absolute error between two feature arrays, and its per-pose histogram.
double feature_mae(const std::vector<float>& a, const std::vector<float>& b);
std::vector<long> mae_histogram(const std::vector<float>& a, const std::vector<float>& b);

// The Savitzky-Golay filter (centred, or causal) on the features of each run.
std::vector<float> sg_per_run(const RowRuns& runs, const std::vector<float>& features, int window, int order,
                              SavgolMode mode = SavgolMode::kCentered);

// A position filter on each run of `input`, the masked joints invalid (the waist always valid);
// rotations are kept as they are.
WorldPoses filter_positions(const WorldPoses& input, std::span<const std::uint16_t> masks, const RowRuns& runs,
                            const std::function<PointSequence(const PointSequence&)>& filter);

}  // namespace posemend
