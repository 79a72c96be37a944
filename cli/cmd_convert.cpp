// posemend convert: one motion (ASF+AMC, BVH, CSV or a sensor recording) to the paper's Kinect17 CSV, or a whole
// CMU folder (--cmu) with a summary of what it holds.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "cli/commands.h"
#include "cli/config_dir.h"
#include "cli/motion_options.h"
#include "infer/sensor_json.h"
#include "mocap/motion_source.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"

namespace posemend::cli {

namespace {

constexpr const char* kConvertHelp =
    "usage: posemend convert SKELETON.asf MOTION.amc --out OUT.csv [options]\n"
    "       posemend convert MOTION.bvh --out OUT.csv [options]\n"
    "       posemend convert RECORDING --out OUT.csv [--layout NAME] [options]\n"
    "       posemend convert --cmu DIR [--out-dir DIR] [options]\n"
    "\n"
    "Converts motion capture to the paper's Kinect17 CSV (frame,joint,x,y,z,qx,qy,qz,qw,confidence).\n"
    "With --cmu, converts every trial of a CMU folder (DIR/subjects/SS/SS.asf, SS_TT.amc) and prints\n"
    "trials, frames, seconds and the per-trial bone-length spread; a bad trial is skipped and counted.\n"
    "A sensor recording (MSR Action3D, point rows, OpenPose or Azure Kinect JSON) is written in the\n"
    "sensor's camera frame (frame=NAME in the comment line) unless --convention is given.\n"
    "\n"
    "options:\n"
    "  --out FILE            output CSV (one motion)\n"
    "  --out-dir DIR         output folder for --cmu (one CSV per trial); omit to only summarise\n"
    "  --convention C        native (default; right-handed, y up, facing +z) or unity (x mirrored)\n"
    "  --fps F               resample to F frames/s (linear positions, slerp rotations); default: keep\n"
    "  --verbose             print one line per trial\n";

MotionSourceOptions source_options(const Args& a) { return motion_options(a); }

int convert_folder(const Args& a, Convention convention) {
  const std::string dir = a.get("--cmu");
  const std::string out_dir = a.get("--out-dir");
  const MotionSourceOptions opts = source_options(a);
  const double fps = a.fps(0);
  const std::vector<CmuTrial> trials = find_cmu_trials(dir);
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
  const auto t0 = std::chrono::steady_clock::now();
  long frames_in = 0, frames_out = 0;
  double seconds = 0, worst_spread = 0, sum_spread = 0;
  std::string worst_trial;
  int converted = 0, skipped = 0;
  const bool tty = ::isatty(2) != 0;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const CmuTrial& t = trials[i];
    try {
      LoadedMotion m = load_motion({t.asf, t.amc}, opts);
      for (const auto& w : m.warnings) std::fprintf(stderr, "%s\n", w.c_str());
      PoseSequence seq = fps > 0 ? resample(m.sequence, fps) : m.sequence;
      const double spread = bone_length_spread_m(seq);
      frames_in += m.sequence.frames;
      frames_out += seq.frames;
      seconds += (m.sequence.frames - 1) / m.sequence.fps;
      sum_spread += spread;
      if (spread >= worst_spread) {
        worst_spread = spread;
        worst_trial = t.name;
      }
      if (!out_dir.empty()) write_pose_csv(seq, out_dir + "/" + t.name + ".csv", convention);
      ++converted;
      if (a.has("--verbose"))
        std::printf("%-8s %6d frames %7.2f s  bone-length spread %.2e m\n", t.name.c_str(), m.sequence.frames,
                    (m.sequence.frames - 1) / m.sequence.fps, spread);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "warning: skipping trial %s: %s\n", t.name.c_str(), e.what());
      ++skipped;
    }
    // A live counter on a terminal, a plain line every 50 trials otherwise.
    if (!a.has("--verbose") && tty) std::fprintf(stderr, "\rconvert: %zu/%zu trials", i + 1, trials.size());
    else if (!a.has("--verbose") && ((i + 1) % 50 == 0 || i + 1 == trials.size()))
      std::fprintf(stderr, "convert: %zu/%zu trials\n", i + 1, trials.size());
  }
  if (tty && !a.has("--verbose")) std::fprintf(stderr, "\n");
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("CMU folder      %s\n", dir.c_str());
  std::printf("trials          %d converted, %d skipped\n", converted, skipped);
  std::printf("frames          %ld at the source rate (%ld written%s)\n", frames_in, frames_out,
              fps > 0 ? (" at " + std::to_string(static_cast<int>(fps)) + " Hz").c_str() : "");
  std::printf("duration        %.1f s (%.1f min) at 120 Hz nominal\n", seconds, seconds / 60);
  if (converted > 0)
    std::printf("bone spread     mean %.2e m, worst %.2e m (%s): Kinect17 bone length change within a trial\n",
                sum_spread / converted, worst_spread, worst_trial.c_str());
  if (!out_dir.empty()) std::printf("written         %s/*.csv (%s convention)\n", out_dir.c_str(), convention_name(convention));
  std::printf("time            %.2f s\n", elapsed);
  return skipped > 0 && converted == 0 ? 1 : 0;
}

}  // namespace

int run_convert(int argc, char** argv) {
  std::vector<std::string> options = {"--out", "--out-dir", "--convention", "--fps", "--cmu"};
  for (const auto& o : motion_value_options()) options.push_back(o);
  const Args a(argc, argv, options, {"--strict", "--verbose"});
  if (a.help()) {
    std::fputs(kConvertHelp, stdout);
    std::fputs(kMotionInputHelp, stdout);
    return 0;
  }
  Convention convention = Convention::kNative;
  try {
    convention = a.has("--convention") ? parse_convention(a.get("--convention")) : Convention::kNative;
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--convention: ") + e.what());
  }
  a.fps(0);  // checked before any work
  if (a.has("--cmu")) {
    if (!a.positional().empty()) throw UsageError("--cmu takes a folder; give no other input files");
    return convert_folder(a, convention);
  }
  if (a.positional().empty()) throw UsageError("no input, expected SKELETON.asf MOTION.amc, MOTION.bvh or a sensor recording");
  const std::string out = a.required("--out");
  LoadedMotion m = load_any_motion(a.positional(), source_options(a));
  for (const auto& w : m.warnings) std::fprintf(stderr, "%s\n", w.c_str());
  const double fps = a.fps(0);
  const PoseSequence seq = fps > 0 ? resample(m.sequence, fps) : m.sequence;
  const bool sensor_frame = output_in_sensor_frame(a, m);
  if (sensor_frame) write_pose_csv(to_camera_frame(seq, *m.points), out, convention, m.points->source);
  else write_pose_csv(seq, out, convention);
  std::printf("%s: %d frames at %g Hz (%s, mapping %s) -> %s (%s)\n", seq.name.c_str(), seq.frames, seq.fps, std::string(kMotionFormatNames.name(m.format)).c_str(),
              m.mapping.empty() ? "-" : m.mapping.c_str(), out.c_str(),
              sensor_frame ? (m.points->source + " camera frame").c_str()
                           : (std::string(convention_name(convention)) + " convention").c_str());
  return 0;
}

}  // namespace posemend::cli
