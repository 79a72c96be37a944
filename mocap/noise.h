// The noise model of the paper (section 3.2.4): occlusions and displacements, applied to feature
// rows (training data) or to a world-space PoseSequence (the deployment protocol).
//
// Feature rows are kFeatureCount = 112 float32 values (mocap/kinect17.h): 16 feature joints x
// [tx, ty, tz, qx, qy, qz, qw]; feature joint i is Kinect17 joint i + 1 (the waist, joint 0, is
// not in the features and is never touched). Joint masks are 16-bit: bit i = feature joint i.
//
// Occlusion: a row is occluded with probability occlusion_prob; then k joints, k uniform in
// [occluded_min, occluded_max], are chosen uniformly without replacement among the 16. An occluded
// joint's position becomes (0, 0, 0) and its rotation (0, 0, 0, 1), and so does its parent's
// rotation (rotation only; a parent that is the waist is skipped), because the parent's rotation
// cannot be measured without the child.
// Displacement: each joint independently, with probability displacement_prob, gets N(0, sigma^2)
// added to each of its three position features, and, when sigma_rot_rad > 0, a random rotation
// exp(r / 2) with r ~ N(0, sigma_rot_rad^2 I3) (a rotation vector, radians) composed on the left
// (q' = dq * q, a perturbation in the frame the rotations are expressed in), renormalised and
// put on qw >= 0.
// kBoth applies displacement first and occlusion after it, so occluded joints are exactly zero.
//
// Randomness is counter-based: the noise of row i is a pure function of (seed, i, what is drawn),
// never of the order or chunking of calls or of the thread. Design:
//  - key = splitmix64 finaliser chain over (seed, row index, stream id[, joint]): occlusion draws
//    use stream 1 per row; each joint's displacement draws use stream 2 with the joint folded in,
//    so a joint's draws do not depend on how many draws another joint used;
//  - a SplitMix64 generator seeded with the key produces 64-bit words;
//  - uniforms are 53-bit dyadic doubles, bounded integers use the top bits of a 64x64 -> 128-bit
//    product (exact integer arithmetic), normals use Box-Muller on two uniforms.
// Consequence (on purpose): for the same seed and row, kOcclusions and kBoth occlude the same
// joints, and kDisplacements and kBoth add the same displacement, so variants can be compared
// pairwise. The integer draws (which rows and joints) are identical on every platform. The
// arithmetic on the values uses explicit std::fma (correctly rounded everywhere), so the result
// does not depend on compiler flags or FMA hardware (tests pin a checksum; checked with -O0,
// x86-64, x86-64-v3 and -march=native). What remains platform-dependent is the libm: Box-Muller
// uses std::log/std::sin/std::cos in double (glibc here), and a libm that differs in the last
// bit could change a value where that crosses a float rounding boundary.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>

#include "core/enum_names.h"
#include "mocap/kinect17.h"

namespace posemend {

// Parameters of the feature-space noise. All calibration constants live here; the defaults are
// the paper's occlusion statistics (16 % of poses occluded, 1..6 joints) and placeholders for
// the displacement, to be calibrated.
struct NoiseParams {
  double occlusion_prob = 0.16;    // probability that a row has occlusions, [0, 1]
  int occluded_min = 1;            // fewest occluded joints in an occluded row, [0, 16]
  int occluded_max = 6;            // most occluded joints in an occluded row, [occluded_min, 16]
  double displacement_prob = 0.25; // per-joint probability of a displacement, [0, 1]
  double sigma = 0.03;             // std of the position displacement in feature units: mean bone
                                   // lengths (mocap/pipeline.h), so ~1 cm for a 0.3 m mean bone
  double sigma_rot_rad = 0.0;      // std of each rotation-vector component, radians; 0 = off

  // Throws std::invalid_argument naming the first field out of range.
  void validate() const;
};

enum class NoiseVariant { kOcclusions, kDisplacements, kBoth };
inline constexpr EnumNames<NoiseVariant, 3> kNoiseVariantNames{"variant", {"occlusions", "displacements", "both"}};

// Which joints a row's noise touched.
struct RowCorruption {
  std::uint16_t occluded = 0;   // joints set to position 0 and rotation identity
  std::uint16_t displaced = 0;  // joints that received a displacement (occluded ones included)
};

// Joints whose rotation an occlusion mask resets: the occluded joints and their non-waist parents.
std::uint16_t rotation_reset_mask(std::uint16_t occluded);

// Corrupts one row. clean.size() == out.size() == 112; clean and out may be the same buffer.
// row_index is the row's global index in the data set (the counter the noise is keyed on).
// Requires params to be valid (checked: std::invalid_argument).
RowCorruption corrupt_row(std::span<const float> clean, std::span<float> out, std::uint64_t row_index,
                          const NoiseParams& params, NoiseVariant variant, std::uint64_t seed);

// Corrupts consecutive rows [first_row_index, first_row_index + rows): clean.size() ==
// out.size() == rows * 112 (may alias). Identical to calling corrupt_row on each row, so any
// chunking, order or threading of calls gives bit-identical output. `masks`, when not empty,
// must hold one entry per row and receives each row's RowCorruption.
void corrupt_rows(std::span<const float> clean, std::span<float> out, std::size_t first_row_index,
                  const NoiseParams& params, NoiseVariant variant, std::uint64_t seed,
                  std::span<RowCorruption> masks = {});

// World-space noise on a PoseSequence (the deployment protocol: noise on the sensor's output,
// before the pose pipeline). Frame f of the sequence uses counter first_frame_index + f and its
// own stream ids (3 and 4), so it never repeats the feature-space draws.
struct WorldNoiseParams {
  double occlusion_prob = 0.16;       // probability that a frame has occlusions
  int occluded_min = 1;               // among the 16 non-waist joints, as in NoiseParams
  int occluded_max = 6;
  double displacement_prob = 0.25;    // per-joint probability of a displacement
  double sigma_m = 0.03;              // std of the displacement per axis, metres
  bool zero_occluded_position = true; // occluded joints also get position (0, 0, 0), as a
                                      // Kinect reports them, so that nothing downstream can read
                                      // the clean position by ignoring the confidence
  void validate() const;              // throws std::invalid_argument naming the field
};

// Occluded joints get confidence 0 (and position 0 when zero_occluded_position) and the identity
// rotation; a joint whose confidence is already 0 stays 0. Displaced joints get N(0, sigma_m^2)
// added to each world coordinate; rotations are left alone (a sensor that gives positions only
// derives them later). The waist is never touched. kBoth: displacement, then occlusion.
// `out` is resized to `clean` and may be the same object. Returns nothing; per-frame masks go to
// `masks` when it is not empty (one per frame).
void corrupt_sequence_world(const PoseSequence& clean, PoseSequence& out, const WorldNoiseParams& params,
                            NoiseVariant variant, std::uint64_t seed, std::size_t first_frame_index = 0,
                            std::span<RowCorruption> masks = {});

// The generator, exposed for tests and for other counter-based draws.
namespace noise_rng {

// SplitMix64's finaliser (a bijective 64-bit mix).
std::uint64_t mix64(std::uint64_t x);
// The key of (seed, counter, stream, sub): a chain of mix64 over the four words.
std::uint64_t key(std::uint64_t seed, std::uint64_t counter, std::uint64_t stream, std::uint64_t sub = 0);

// SplitMix64 seeded with a key: tiny, fast, statistically good for this use.
class Generator {
 public:
  explicit Generator(std::uint64_t key) : state_(key) {}
  std::uint64_t next_u64();
  double uniform();                       // [0, 1), multiples of 2^-53
  double uniform_open();                  // (0, 1], multiples of 2^-53
  std::uint32_t below(std::uint32_t n);   // uniform integer in [0, n), n >= 1
  double normal();                        // N(0, 1), Box-Muller (caches the second value)

 private:
  std::uint64_t state_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace noise_rng

}  // namespace posemend
