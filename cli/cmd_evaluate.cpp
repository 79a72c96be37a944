// posemend evaluate: the paper's tables and the baselines on the held-out test split (train/evaluate.h).
#include <cstdio>

#include <cstdlib>
#include <filesystem>

#include "cli/commands.h"
#include "cli/config_dir.h"
#include "mocap/limits.h"
#include "mocap/pose_csv.h"
#include "mocap/savgol.h"
#include "train/evaluate.h"

namespace posemend::cli {

namespace {
constexpr const char* kHelp =
    "usage: posemend evaluate --models A.h5 [B.h5 ...] --data cmu.h5 [--json OUT.json] [options]\n"
    "\n"
    "On the test split of the prepared file (whole sequences in time order): the MAE over the 112\n"
    "normalised features of each model and of the corrupted input itself, per test noise (both,\n"
    "occlusions, displacements), without and with the Savitzky-Golay filter (the paper's Tables 2 and\n"
    "4); the same cells in physical units after decoding (MPJPE mm, on occluded joints too, rotation\n"
    "error, bone-length error, jitter); classic filters as baselines (hold last valid, linear\n"
    "interpolation, One Euro default and tuned on training sequences, the Kinect SDK's Holt filter\n"
    "with its two presets, Savitzky-Golay alone) with their latency; and the deployment protocol\n"
    "(noise on world joints, the pipeline estimating scale and waist from the noisy input).\n"
    "\n"
    "options:\n"
    "  --models FILE...     model files (labelled by the input they were trained on)\n"
    "  --data FILE          prepared HDF5 file (posemend prepare)\n"
    "  --split S            subject or random_frames (default: the file's default split)\n"
    "  --sg-window M        Savitzky-Golay window (odd, default 7)\n"
    "  --sg-order N         Savitzky-Golay polynomial order (default 2)\n"
    "  --no-deployment      skip the deployment protocol\n"
    "  --msr DIR            MSR Action3D folder for the Kinect analog of Tables 3 and 5 (default:\n"
    "                       $POSEMEND_SHARED or ../shared, data/kinect/msr-action3d, when present)\n"
    "  --no-kinect          skip the Kinect analog\n"
    "  --json FILE          write every figure, with the model files' hashes, as JSON\n";
}  // namespace

int run_evaluate(int argc, char** argv) {
  const Args a(argc, argv, {"--data", "--split", "--sg-window", "--sg-order", "--json", "--msr"}, {"--no-deployment", "--no-kinect", "--quiet"}, {"--models"});
  if (a.help()) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  EvalConfig c;
  c.split = a.get("--split");
  c.sg_window = static_cast<int>(a.get_int("--sg-window", c.sg_window, 3, limits::kMaxSavgolWindow));
  c.sg_order = static_cast<int>(a.get_int("--sg-order", c.sg_order, 0, limits::kMaxSavgolWindow));
  try {
    validate_savgol(c.sg_window, c.sg_order);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--sg-window/--sg-order: ") + e.what());
  }
  c.deployment = !a.has("--no-deployment");
  if (!a.has("--no-kinect")) {
    std::string msr = a.get("--msr");
    if (msr.empty()) {
      const char* env = std::getenv("POSEMEND_SHARED");
      const std::string shared = env != nullptr && *env != '\0' ? env : "../shared";
      if (std::filesystem::is_directory(shared + "/data/kinect/msr-action3d")) msr = shared + "/data/kinect/msr-action3d";
    } else if (!std::filesystem::is_directory(msr)) {
      throw UsageError("--msr " + msr + ": not a directory");
    }
    c.msr_dir = msr;
    c.msr_mapping = config_dir() + "/skeletons/msr_action3d.tsv";
  }
  const EvalResult r = evaluate_models(a.values("--models"), a.required("--data"), c, !a.has("--quiet"));
  std::fputs(r.tables().c_str(), stdout);
  if (a.has("--json")) {
    write_file_atomically(a.get("--json"), r.to_json().dump(2) + "\n");
    std::printf("\nwritten %s\n", a.get("--json").c_str());
  }
  return 0;
}

}  // namespace posemend::cli
