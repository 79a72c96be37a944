// posemend fit-noise: the sensor noise model fitted to a folder of real recordings (train/fit_noise.h).
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "cli/config_dir.h"
#include "core/text.h"
#include "mocap/limits.h"
#include "train/fit_noise.h"
#include "train/noise_config.h"

namespace posemend::cli {

namespace {
constexpr const char* kFitNoiseHelp =
    "usage: posemend fit-noise DIR --out noise.json [options]\n"
    "\n"
    "Fits the sensor noise model (occlusion runs per joint, chain coupling, whole-limb dropouts, bursts of\n"
    "a few kinds, groups of joints lost together as patterns, AR(2) jitter correlated between neighbouring\n"
    "joints with its depth dependence, bone-length jitter)\n"
    "to the real recordings in DIR: MSR Action3D\n"
    "files (*_skeleton3D.txt) and Kinect17 CSVs with confidences (*.csv). Frames without a skeleton are\n"
    "skipped; MSR's structural c = 0 points are not occlusions. Prints the measured statistics beside\n"
    "those of the fitted model simulated over as many frames, and writes the parameters as JSON (the\n"
    "format prepare's noise/sensor_file reads), atomically.\n"
    "\n"
    "options:\n"
    "  --out FILE        the parameters (JSON)\n"
    "  --mapping FILE    MSR skeleton mapping (default: configs/skeletons/msr_action3d.tsv)\n"
    "  --fps F           MSR frame rate (default 15; the files do not say)\n"
    "  --seed N          seed of the simulations (default 20240311)\n";
}  // namespace

int run_fit_noise(int argc, char** argv) {
  const Args a(argc, argv, {"--out", "--mapping", "--fps", "--seed"}, {});
  if (a.help()) {
    std::fputs(kFitNoiseHelp, stdout);
    return 0;
  }
  if (a.positional().size() != 1) throw UsageError("expected one folder of recordings");
  const std::string dir = a.positional().front();
  const std::string out = a.required("--out");
  const std::string mapping = a.get("--mapping", config_dir() + "/skeletons/msr_action3d.tsv");
  const double fps = a.fps(15.0);
  FitNoiseOptions options;
  options.seed = static_cast<std::uint64_t>(a.get_int("--seed", static_cast<long>(options.seed), 0, limits::kMaxSeed));
  const std::vector<NoiseRecording> recordings = read_noise_recordings(dir, mapping, fps);
  const NoiseFit fit = fit_sensor_noise(recordings, options);
  std::fputs(format_noise_comparison(fit.measured, fit.simulated, fit.params).c_str(), stdout);
  nlohmann::ordered_json doc;
  doc["source"] = "posemend fit-noise " + std::filesystem::path(dir).filename().string() + ": " + std::to_string(recordings.size()) +
                  " recordings, " + std::to_string(fit.measured.frames) + " frames with a skeleton, seed " + std::to_string(options.seed);
  const nlohmann::json params = sensor_noise_to_json(fit.params);
  for (const char* key : {"fps", "occlusion", "jitter", "bone_length_sigma"}) doc[key] = params[key];
  if (const auto parent = std::filesystem::path(out).parent_path(); !parent.empty()) std::filesystem::create_directories(parent);
  write_file_atomically(out, doc.dump(2) + "\n");
  std::printf("wrote %s\n", out.c_str());
  return 0;
}

}  // namespace posemend::cli
