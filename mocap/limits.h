// Physical plausibility limits for every numeric input (motion files and command-line options),
// in one place. Each is far outside what a body, a capture volume or a sensor produces, and far
// inside the range where the arithmetic downstream (squares, rotation products, float32
// features) stays finite: a value past one is a corrupt or hostile file, never a recording.
#pragma once

#include <cstddef>
#include <cstdint>

#include <cstdio>
#include <string>
#include <string_view>

namespace posemend::limits {

// Positions (metres from the origin): capture volumes and depth sensors span tens of metres.
inline constexpr double kMaxPositionM = 1e3;
// Bone lengths and BVH joint offsets (metres): a human bone is under 1 m; 100 m admits any rig.
inline constexpr double kMaxBoneLengthM = 100;
// Angles (degrees): exporters unwrap spins continuously; 1e5 deg is 278 turns, still exact
// enough in double for sin and cos.
inline constexpr double kMaxAngleDeg = 1e5;
// Frame times (seconds per frame): 10 kHz capture to one frame per 10 s.
inline constexpr double kMinFrameTimeS = 1e-4, kMaxFrameTimeS = 10;
// Frame rates (Hz): the inverse of the frame times.
inline constexpr double kMinRateHz = 1 / kMaxFrameTimeS, kMaxRateHz = 1 / kMinFrameTimeS;
// Length units (metres per file unit: ASF `:units length`, BVH --bvh-units): 10 um to 100 m.
inline constexpr double kMinMetresPerUnit = 1e-5, kMaxMetresPerUnit = 100;
// Frames one resampling may produce: 9 hours at 30 Hz, about 1 GB of poses.
inline constexpr long kMaxFrames = 1'000'000;
// The largest frame number an AMC file may give (a file may start counting anywhere, but below
// this the numbers and the one after the last stay far inside int).
inline constexpr long long kMaxAmcFrameNumber = 1'000'000'000;
// The longest line `stream` reads from its input (a frame of 33 landmarks is under 4 KB): a
// longer one is refused unread, so no input can make it hold more than this in memory.
inline constexpr std::size_t kMaxStreamLineBytes = 1 << 20;
// Savitzky-Golay window (samples): 8 s at 120 Hz, past any motion's time scale; its weights
// table holds window^2 doubles (8 MB).
inline constexpr int kMaxSavgolWindow = 1001;
// Worker threads of one process (0 in a config or option means every core), and the training
// processes a sweep runs at once: far past any machine this runs on, far below what exhausts
// the process table.
inline constexpr long kMaxThreads = 1024;
inline constexpr long kMaxJobs = 256;
// Seeds given on the command line: non-negative, and exact in a JSON number (2^53).
inline constexpr std::int64_t kMaxSeed = std::int64_t{1} << 53;
// A quaternion read from a file: a unit one to 9 digits; the slack covers rounding.
inline constexpr double kQuaternionNormTolerance = 1e-3;

// "%g" of a value, for messages.
inline std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// "WHAT VALUE is not plausible (expected at most LIMIT UNIT in magnitude)".
inline std::string implausible(std::string_view what, double value, double limit, std::string_view unit) {
  return std::string(what) + " " + number(value) + " is not plausible (expected at most " + number(limit) + " " +
         std::string(unit) + " in magnitude)";
}

// "WHAT VALUE is not plausible (expected LO to HI UNIT)".
inline std::string out_of_range(std::string_view what, double value, double lo, double hi, std::string_view unit) {
  return std::string(what) + " " + number(value) + " is not plausible (expected " + number(lo) + " to " + number(hi) + " " +
         std::string(unit) + ")";
}

}  // namespace posemend::limits
