// Time of `posemend prepare` over the shared CMU set (221 trials) with 1 thread and with all
// cores, and their ratio, for the default (paper) config and for configs/prepare_sensor.json (the
// sensor noise and every augmentation on). The floor: under 20 s on this 2-core machine.
// Usage: bench_prepare [CMU_DIR]
#include <omp.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "core/allocator.h"
#include "core/json_config.h"
#include "train/prepare.h"

int main(int argc, char** argv) {
  using namespace posemend;
  keep_freed_memory();  // as `posemend prepare` runs (cli/main.cpp, core/allocator.h)
  std::string dir = std::string(POSEMEND_SHARED_DEFAULT) + "/data/cmu";
  if (const char* env = std::getenv("POSEMEND_SHARED")) dir = std::string(env) + "/data/cmu";
  if (argc > 1) dir = argv[1];
  if (!std::filesystem::is_directory(dir)) {
    std::printf("bench_prepare: skipped, no CMU folder at %s\n", dir.c_str());
    return 0;
  }
  const std::string out = std::filesystem::temp_directory_path() / "posemend-bench-prepare.h5";
  const std::string source = POSEMEND_SOURCE_DIR;
  const std::string sensor_file = source + "/configs/prepare_sensor.json";
  const nlohmann::json sensor_json = read_json_file(sensor_file);
  const struct {
    const char* name;
    PrepareConfig config;
  } cases[] = {{"default", PrepareConfig::from_json(nullptr, "defaults")},
               {"sensor + augmentation", PrepareConfig::from_json(&sensor_json, sensor_file)}};
  const int cores = omp_get_num_procs();
  for (const auto& c : cases) {
    double t1 = 0, tn = 0;
    for (int threads : {1, cores}) {
      omp_set_num_threads(threads);
      const PrepareSummary s = prepare_dataset(dir, out, c.config, source + "/configs/skeletons", false);
      std::printf("prepare (%s), %d thread%s: %.2f s for %d trials, %ld rows (%ld augmented; %.0f source frames/s)\n", c.name, threads,
                  threads == 1 ? "" : "s", s.seconds, s.trials, s.rows, s.augmented_rows, static_cast<double>(s.source_frames) / s.seconds);
      (threads == 1 ? t1 : tn) = s.seconds;
    }
    std::printf("prepare (%s): speed-up with %d threads %.2fx; floor 20 s -> %s\n", c.name, cores, t1 / tn, tn < 20 ? "met" : "NOT met");
  }
  std::filesystem::remove(out);
  return 0;
}
