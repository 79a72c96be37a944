// posemend prepare: the CMU set -> one HDF5 file of clean and corrupted features (train/prepare.h).
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "cli/config_dir.h"
#include "cli/config_option.h"
#include "train/prepare.h"

namespace posemend::cli {

namespace {
constexpr const char* kPrepareHelp =
    "usage: posemend prepare --cmu DIR --out cmu.h5 [--config configs/prepare.json] [--print-config]\n"
    "\n"
    "Reads every CMU trial (DIR/subjects/SS/SS.asf, SS_TT.amc), resamples it, encodes it with the pose\n"
    "pipeline and writes the clean features with three corrupted variants (occlusions, displacements,\n"
    "both), per-row transforms, sequences and splits to one HDF5 file (layout: README, 'Data formats').\n"
    "With noise.model \"sensor\" it adds /features/sensor (the fitted sensor noise, configs/noise/), and\n"
    "the augment keys add mirrored, re-proportioned and re-timed copies of the training trials.\n"
    "A trial that cannot be read is skipped with a warning and counted. Prints the mean absolute error\n"
    "between clean and corrupted features, the figure the paper's 'Corrupt' row reports.\n"
    "\n"
    "options:\n"
    "  --cmu DIR          CMU folder\n"
    "  --out FILE         output HDF5 (written to a temporary name, renamed when complete)\n"
    "  --config FILE      JSON config; unknown keys are errors (see --print-config)\n"
    "  --print-config     print every key with its default and description, and exit\n"
    "  --quiet            no progress on stderr\n";
}  // namespace

int run_prepare(int argc, char** argv) {
  const Args a(argc, argv, {"--cmu", "--out", "--config"}, {"--print-config", "--quiet"});
  if (a.help()) {
    std::fputs(kPrepareHelp, stdout);
    return 0;
  }
  if (a.has("--print-config")) return print_reference_config<PrepareConfig>();
  const std::string cmu = a.required("--cmu");
  const std::string out = a.required("--out");
  const ConfigArg cfg = read_config_option(a);
  const PrepareConfig config = PrepareConfig::from_json(cfg.get(), cfg.file);
  if (const auto parent = std::filesystem::path(out).parent_path(); !parent.empty()) std::filesystem::create_directories(parent);
  const PrepareSummary s = prepare_dataset(cmu, out, config, config_dir() + "/skeletons", !a.has("--quiet"));
  for (const auto& w : s.warnings) std::fprintf(stderr, "%s\n", w.c_str());
  std::printf("prepared        %s\n", out.c_str());
  std::printf("trials          %d read, %d skipped\n", s.trials, s.skipped);
  std::printf("rows            %ld at %g Hz (from %ld source frames); %ld test rows (%.1f%%, subjects",
              s.rows, config.fps, s.source_frames, s.test_rows, 100.0 * static_cast<double>(s.test_rows) / static_cast<double>(s.rows));
  for (const auto& t : config.test_subjects) std::printf(" %s", t.c_str());
  std::printf(")\n");
  std::printf("corruption MAE  occlusions %.4f   displacements %.4f   both %.4f\n", s.mae_occlusions, s.mae_displacements, s.mae_both);
  std::printf("paper (Table 2) occlusions 0.0618   displacements 0.0127   both 0.0724\n");
  if (config.noise_model == NoiseModel::kSensor) std::printf("sensor noise    MAE %.4f (/features/sensor, %s)\n", s.mae_sensor, config.sensor_file.c_str());
  if (config.augment.any())
    std::printf("augmented       %ld copies of training trials, %ld rows (training only)\n", s.augmented_sequences, s.augmented_rows);
  std::printf("time            %.2f s\n", s.seconds);
  return 0;
}

}  // namespace posemend::cli
