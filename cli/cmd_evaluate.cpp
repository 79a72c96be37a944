// posemend evaluate: the paper's tables and the baselines on the held-out test split (train/evaluate.h).
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/config_dir.h"
#include "cli/filter_options.h"
#include "cli/model_option.h"
#include "mocap/pose_csv.h"
#include "mocap/sensor_noise.h"
#include "train/evaluate.h"
#include "train/noise_config.h"

namespace posemend::cli {

namespace {
constexpr const char* kEvaluateHelp =
    "usage: posemend evaluate --models A.h5 [B.h5 ...] --data cmu.h5 [--json OUT.json] [options]\n"
    "       posemend evaluate --folds DATA1.h5 MODEL1.h5 DATA2.h5 MODEL2.h5 ... [--json OUT.json] [options]\n"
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
    "Beside the paper's tables, the honest protocol: every noise variant in the file (with the sensor\n"
    "noise when it was prepared with it), MPJPE on visible and on occluded joints, the gap length at\n"
    "which each method's error on occluded joints doubles, and One Euro and Holt tuned per noise on\n"
    "training sequences; and the honest Kinect analog: tracked MSR Action3D joints hidden with the\n"
    "sensor's occlusion process, each method's recovery scored against the sensor's own values.\n"
    "\n"
    "options:\n"
    "  --models FILE...     model files (labelled by the input they were trained on)\n"
    "  --data FILE          prepared HDF5 file (posemend prepare)\n"
    "  --folds D M ...      leave-subjects-out: pairs of a prepared file (each with its own held-out\n"
    "                       subjects) and the model trained on it; every figure pooled over the folds\n"
    "  --split S            subject or random_frames (default: the file's default split)\n"
    ;
// After the Savitzky-Golay options (filter_options.h prints them with their defaults).
constexpr const char* kEvaluateHelpTail =
    "  --no-deployment      skip the deployment protocol\n"
    "  --msr DIR            MSR Action3D folder for the Kinect analog of Tables 3 and 5 (default:\n"
    "                       $POSEMEND_SHARED or ../shared, data/kinect/msr-action3d, when present)\n"
    "  --msr-subjects LIST  only these MSR subjects in the Kinect analogs: 1-5, 6-10 or 1,3,5 (default:\n"
    "                       all; choose settings on some subjects, read the figures on the others)\n"
    "  --no-kinect          skip the Kinect analogs\n"
    "  --noise FILE         sensor noise parameters (posemend fit-noise): the deployment protocol's fourth\n"
    "                       test noise, and the occlusion process that hides joints in the honest Kinect\n"
    "                       analog (default: configs/noise/kinect_v1_msr_2026-12.json, the fit the shipped\n"
    "                       models and the README's figures were made with, when present; else no sensor\n"
    "                       column, and the built-in SensorNoiseParams defaults, which hide nothing)\n"
    "  --json FILE          write every figure, with the model files' hashes, as JSON\n"
    "  --precision P        fp32 (default) | fp16 | bf16 | int8 | w8a8: the models' network weights, as\n"
    "                       `denoise --precision` runs them (what a deployment precision costs)\n";
// "--msr-subjects 1-5" / "6,8,10": ascending, unique subject numbers in [1, 99].
std::vector<int> msr_subjects_option(const std::string& text) {
  std::vector<int> out;
  std::size_t at = 0;
  const auto bad = [&](const std::string& why) {
    return UsageError("--msr-subjects " + text + ": " + why + " (expected subject numbers 1-99 as 1-5 or 1,3,5)");
  };
  const auto number = [&](std::size_t& i) {
    std::size_t j = i;
    while (j < text.size() && j - i < 3 && std::isdigit(static_cast<unsigned char>(text[j])) != 0) ++j;
    if (j == i) throw bad("expected a number at character " + std::to_string(i + 1));
    const int v = std::stoi(text.substr(i, j - i));
    if (v < 1 || v > 99) throw bad(std::to_string(v) + " is not a subject number");
    i = j;
    return v;
  };
  while (true) {
    const int lo = number(at);
    int hi = lo;
    if (at < text.size() && text[at] == '-') hi = number(++at);
    if (hi < lo) throw bad("the range " + std::to_string(lo) + "-" + std::to_string(hi) + " is empty");
    for (int v = lo; v <= hi; ++v) out.push_back(v);
    if (at == text.size()) break;
    if (text[at] != ',') throw bad("unexpected character at " + std::to_string(at + 1));
    ++at;
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace

int run_evaluate(int argc, char** argv) {
  const Args a(argc, argv, {"--data", "--split", "--sg-window", "--sg-order", "--json", "--msr", "--msr-subjects", "--noise", "--precision"}, {"--no-deployment", "--no-kinect", "--quiet"}, {"--models", "--folds"});
  if (a.help()) {
    std::fputs(kEvaluateHelp, stdout);
    std::fputs(savgol_options_help(23).c_str(), stdout);
    std::fputs(kEvaluateHelpTail, stdout);
    return 0;
  }
  EvalConfig c;
  if (a.has("--split")) {
    try {
      c.split = kDataSplitNames.parse(a.get("--split"));
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--split: ") + e.what());
    }
  }
  savgol_from_args(a, c.sg_window, c.sg_order);
  c.deployment = !a.has("--no-deployment");
  c.precision = precision_from_args(a);
  // The sensor noise: the deployment protocol's fourth noise and the honest Kinect analog's hiding.
  if (a.has("--noise") && !c.deployment && a.has("--no-kinect"))
    throw UsageError("--noise is for the deployment protocol and the Kinect analog, which --no-deployment and --no-kinect skip");
  std::string noise_file = a.get("--noise");
  if (noise_file.empty() && std::filesystem::is_regular_file(config_dir() + "/noise/kinect_v1_msr_2026-12.json"))
    noise_file = config_dir() + "/noise/kinect_v1_msr_2026-12.json";
  SensorNoiseParams params;  // the defaults: zero occlusion rates, no jitter
  if (!noise_file.empty()) {
    params = read_sensor_noise_file(noise_file);
    c.deployment_sensor = params;
  }
  if (a.has("--msr-subjects") && a.has("--no-kinect")) throw UsageError("--msr-subjects is for the Kinect analogs, which --no-kinect skips");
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
    if (a.has("--msr-subjects")) {
      if (msr.empty()) throw UsageError("--msr-subjects: no MSR Action3D folder (give --msr DIR)");
      c.msr_subjects = msr_subjects_option(a.get("--msr-subjects"));
    }
    c.msr_mapping = config_dir() + "/skeletons/msr_action3d.tsv";
    c.kinect_hide_source = noise_file.empty() ? "SensorNoiseParams defaults" : "occlusion process of " + noise_file;
    c.kinect_hide = [params, seed = c.seed](int frames, double fps, std::uint64_t key) {
      return sample_occlusion_masks(frames, fps, params, seed, key);
    };
  }
  EvalResult r;
  if (a.has("--folds")) {
    const std::vector<std::string>& v = a.values("--folds");
    if (a.has("--models") || a.has("--data")) throw UsageError("--folds replaces --models and --data");
    if (v.size() < 2 || v.size() % 2 != 0) throw UsageError("--folds takes pairs: DATA.h5 MODEL.h5 [DATA.h5 MODEL.h5 ...]");
    std::vector<std::pair<std::string, std::string>> folds;
    for (std::size_t i = 0; i < v.size(); i += 2) folds.emplace_back(v[i], v[i + 1]);
    r = evaluate_folds(folds, c, !a.has("--quiet"));
  } else {
    r = evaluate_models(a.values("--models"), a.required("--data"), c, !a.has("--quiet"));
  }
  std::fputs(r.tables().c_str(), stdout);
  if (a.has("--json")) {
    write_file_atomically(a.get("--json"), r.to_json().dump(2) + "\n");
    std::printf("\nwritten %s\n", a.get("--json").c_str());
  }
  return 0;
}

}  // namespace posemend::cli
