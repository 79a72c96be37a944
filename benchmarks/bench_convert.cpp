// Parse + forward kinematics + Kinect17 retargeting throughput over the shared CMU set on one
// thread, against a plain-Python parse and a vectorised numpy kinematics of the same trials run
// in the same invocation (benchmarks/numpy_amc_reference.py). File reading is timed apart.
// Usage: bench_convert [CMU_DIR] [--reps N] [--python-trials N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/text.h"
#include "mocap/amc.h"
#include "mocap/asf.h"
#include "mocap/motion_source.h"
#include "mocap/retarget.h"

using namespace posemend;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  std::string dir = std::string(POSEMEND_SHARED_DEFAULT) + "/data/cmu";
  if (const char* env = std::getenv("POSEMEND_SHARED")) dir = std::string(env) + "/data/cmu";
  int reps = 3, python_trials = 25;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (a == "--python-trials" && i + 1 < argc) python_trials = std::atoi(argv[++i]);
    else dir = a;
  }
  std::vector<CmuTrial> trials;
  try {
    trials = find_cmu_trials(dir);
  } catch (const std::exception& e) {
    std::printf("bench_convert: skipped, %s\n", e.what());
    return 0;
  }
  const SkeletonMapping mapping = read_mapping(std::string(POSEMEND_SOURCE_DIR) + "/configs/skeletons/cmu_asf.tsv");

  // Read every file once (I/O is not what is measured).
  const auto r0 = Clock::now();
  std::vector<std::string> asf_text, amc_text;
  std::size_t bytes = 0;
  for (const CmuTrial& t : trials) {
    asf_text.push_back(read_text_file(t.asf));
    amc_text.push_back(read_text_file(t.amc));
    bytes += amc_text.back().size();
  }
  const double read_s = std::chrono::duration<double>(Clock::now() - r0).count();

  std::vector<double> times;
  long frames = 0;
  double parse_s = 0, fk_s = 0, retarget_s = 0;
  for (int rep = 0; rep < reps; ++rep) {
    frames = 0;
    parse_s = fk_s = retarget_s = 0;
    const auto t0 = Clock::now();
    std::string last;
    AsfSkeleton sk;
    for (std::size_t i = 0; i < trials.size(); ++i) {
      const auto a = Clock::now();
      if (trials[i].asf != last) {
        sk = AsfSkeleton::build(parse_asf(asf_text[i], trials[i].asf));
        last = trials[i].asf;
      }
      const AmcMotion m = parse_amc(amc_text[i], trials[i].amc, sk);
      const auto b = Clock::now();
      const SegmentTrack tr = amc_forward_kinematics(sk, m);
      const auto c = Clock::now();
      const PoseSequence seq = Retargeter(mapping, tr).run(tr, trials[i].name);
      const auto d = Clock::now();
      frames += seq.frames;
      parse_s += std::chrono::duration<double>(b - a).count();
      fk_s += std::chrono::duration<double>(c - b).count();
      retarget_s += std::chrono::duration<double>(d - c).count();
    }
    times.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  std::sort(times.begin(), times.end());
  const double best = times.front();
  const double ours = static_cast<double>(frames) / best;
  const double mb = static_cast<double>(bytes) / 1e6;
  const auto per = [&](double s) { return static_cast<double>(frames) / s; };
  std::printf("posemend (1 thread): %zu trials, %ld frames, %.1f MB of AMC\n", trials.size(), frames, mb);
  std::printf("  end to end      %9.0f frames/s  %6.1f MB/s  (best of %d: %.3f s; median %.3f s)\n", ours, mb / best, reps,
              best, times[times.size() / 2]);
  std::printf("  parse           %9.0f frames/s\n  kinematics      %9.0f frames/s\n  retarget        %9.0f frames/s\n",
              per(parse_s), per(fk_s), per(retarget_s));
  std::printf("  file reading    %.3f s (%.0f MB/s, not included)\n", read_s, mb / read_s);

  // Baseline, same run: Python parse + numpy kinematics on the first N trials.
  std::string cmd = "/usr/bin/python3 " + std::string(POSEMEND_SOURCE_DIR) + "/benchmarks/numpy_amc_reference.py";
  for (int i = 0; i < python_trials && i < static_cast<int>(trials.size()); ++i) cmd += " " + trials[static_cast<std::size_t>(i)].asf + " " + trials[static_cast<std::size_t>(i)].amc;
  cmd += " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  char buf[512] = {0};
  std::string line;
  if (p != nullptr) {
    while (std::fgets(buf, sizeof buf, p) != nullptr) line += buf;
    pclose(p);
  }
  auto field = [&](const std::string& key) {
    const auto pos = line.find("\"" + key + "\": ");
    return pos == std::string::npos ? 0.0 : std::atof(line.c_str() + pos + key.size() + 4);
  };
  const double py_parse = field("parse_frames_per_s"), py_fk = field("fk_frames_per_s"), py_total = field("end_to_end_frames_per_s");
  if (py_total > 0) {
    std::printf("baseline (python parse + numpy FK, first %d trials, %0.f frames):\n", python_trials, field("frames"));
    std::printf("  parse %9.0f frames/s   FK %9.0f frames/s   end to end %9.0f frames/s\n", py_parse, py_fk, py_total);
    std::printf("ratio posemend / baseline: parse %.1fx, kinematics %.1fx (ours incl. quaternions), end to end %.1fx\n",
                per(parse_s) / py_parse, per(fk_s) / py_fk, ours / py_total);
  } else {
    std::printf("baseline: python3 with numpy not available, no ratio\n");
  }
  std::printf("floor: 250000 frames/s end to end -> %s\n", ours >= 250000 ? "met" : "NOT met");
  return 0;
}
