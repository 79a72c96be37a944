// Parse + forward kinematics + Kinect17 retargeting throughput over the shared CMU set on one
// thread, against a plain-Python parse and a vectorised numpy kinematics of the same trials run
// in the same invocation (benchmarks/numpy_amc_reference.py). File reading is timed apart. The
// set is timed twice: with the C library allocator's defaults, then with freed memory kept as
// posemend's commands run (core/allocator.h); the ratios and the floor use the second.
// Usage: bench_convert [CMU_DIR] [--reps N] [--python-trials N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/allocator.h"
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
    if (a == "--reps" && i + 1 < argc) reps = std::max(1, std::atoi(argv[++i]));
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

  // One timing of the whole set: best and median of `reps` passes, and the phases of the last.
  struct Timing {
    double best = 0, median = 0, parse_s = 0, fk_s = 0, retarget_s = 0;
    long frames = 0;
  };
  auto measure = [&] {
    Timing t;
    std::vector<double> times(static_cast<std::size_t>(reps));
    for (double& time : times) {
      t.frames = 0;
      t.parse_s = t.fk_s = t.retarget_s = 0;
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
        t.frames += seq.frames;
        t.parse_s += std::chrono::duration<double>(b - a).count();
        t.fk_s += std::chrono::duration<double>(c - b).count();
        t.retarget_s += std::chrono::duration<double>(d - c).count();
      }
      time = std::chrono::duration<double>(Clock::now() - t0).count();
    }
    std::sort(times.begin(), times.end());
    t.best = times.front();
    t.median = times[times.size() / 2];
    return t;
  };
  const double mb = static_cast<double>(bytes) / 1e6;
  auto report = [&](const char* what, const Timing& t) {
    const auto per = [&](double s) { return static_cast<double>(t.frames) / s; };
    std::printf("posemend (1 thread, %s): %zu trials, %ld frames, %.1f MB of AMC\n", what, trials.size(), t.frames, mb);
    std::printf("  end to end      %9.0f frames/s  %6.1f MB/s  (best of %d: %.3f s; median %.3f s)\n", per(t.best),
                mb / t.best, reps, t.best, t.median);
    std::printf("  parse           %9.0f frames/s\n  kinematics      %9.0f frames/s\n  retarget        %9.0f frames/s\n",
                per(t.parse_s), per(t.fk_s), per(t.retarget_s));
    return per(t.best);
  };
  // First with the C library's allocator defaults (as a host application may run the library),
  // then as posemend's commands run (cli/main.cpp: core/allocator.h keep_freed_memory).
  const Timing defaults = measure();
  report("the allocator's defaults", defaults);
  posemend::keep_freed_memory();
  const Timing kept = measure();
  const double ours = report("freed memory kept, as posemend's commands run", kept);
  std::printf("  kept / defaults: %.2fx end to end\n", defaults.best / kept.best);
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
                static_cast<double>(kept.frames) / kept.parse_s / py_parse, static_cast<double>(kept.frames) / kept.fk_s / py_fk,
                ours / py_total);
  } else {
    std::printf("baseline: python3 with numpy not available, no ratio\n");
  }
  std::printf("floor: 250000 frames/s end to end -> %s\n", ours >= 250000 ? "met" : "NOT met");
  return 0;
}
