// posemend denoise: a recording (ASF/AMC, BVH, the paper's CSV, a sensor's skeletons) through a trained
// denoiser (infer/denoiser.h) to the paper's CSV, a BVH with a Kinect17 hierarchy, or the viewer
// JSON (infer/pose_json.h), optionally after corrupting a clean source with the noise model.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>

#include "cli/commands.h"
#include "cli/config_dir.h"
#include "cli/filter_options.h"
#include "cli/model_option.h"
#include "cli/motion_options.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/text.h"
#include "infer/denoiser.h"
#include "infer/pose_json.h"
#include "infer/sensor_json.h"
#include "mocap/kinect17_bvh.h"
#include "mocap/limits.h"
#include "mocap/motion_source.h"
#include "mocap/noise.h"
#include "mocap/pose_csv.h"

namespace posemend::cli {

namespace {

constexpr const char* kDenoiseHelp =
    "usage: posemend denoise [--model MODEL.h5|MODEL.pmd] INPUT... --out OUT [options]\n"
    "\n"
    "Denoises one recording with a trained model: encode (occluded joints get the occlusion encoding),\n"
    "network, temporal filter, decode. INPUT is SKELETON.asf MOTION.amc, MOTION.bvh, POSES.csv (the paper's\n"
    "CSV, confidence 0 = occluded), an MSR Action3D aAA_sSS_eEE_skeleton3D.txt (15 Hz, mapped with\n"
    "configs/skeletons/msr_action3d.tsv), sensor point rows (--layout), OpenPose JSON (a file or folder) or\n"
    "Azure Kinect JSON; the format is told from the content. Every output joint is the model's estimate\n"
    "(confidence 1). CSV output of a sensor recording is in the sensor's camera frame (frame=NAME in its\n"
    "comment line; posemend reads it back into the internal frame) unless --convention is given.\n"
    "\n"
    "options:\n";
// After --model (cli/model_option.h).
constexpr const char* kDenoiseHelpOptions =
    "  --out FILE            output; its format is --format or the extension (.csv, .bvh, .json)\n"
    "  --format F            csv: the paper's CSV; bvh: Kinect17 hierarchy, ZYX Euler channels, metres\n"
    "                        (Blender: import at scale 1); json: the viewer format (infer/pose_json.h)\n"
    "  --filter F            none | sg (centred Savitzky-Golay, the paper) | sg-causal | one-euro (default:\n"
    "                        the model's own filter, e.g. the default model's One Euro; sg for a model\n"
    "                        without one); without --filter the options below adjust the model's own\n"
    ;
// After the filter options (filter_options.h prints them with their defaults).
constexpr const char* kDenoiseHelpTail =
    "  --scale S             first-frame | running-median: the bone-length scale (default: the model's)\n"
    "  --convention C        native (default) | unity: of the CSV/JSON output, and of a CSV input without\n"
    "                        a comment line (BVH output is always native: right-handed, y up); given, a\n"
    "                        sensor recording's CSV is written in that convention, not the sensor's frame\n"
    "  --compare             JSON only: also the input as read (occluded joints listed in \"occluded\") and,\n"
    "                        with --corrupt, the ground truth (the clean source)\n"
    "  --corrupt V           occlusions | displacements | both: corrupt the (clean) source first with the\n"
    "                        world-space noise model (mocap/noise.h defaults: 16% of frames with 1-6\n"
    "                        occluded joints, 25% of joints displaced by 3 cm); not for MSR recordings\n"
    "  --seed N              seed of --corrupt (default 1)\n"
    "  --fps F               resample the input to F frames/s first (default: keep the source's rate)\n"
    "  --bvh-out-units U     m (default) | cm: length unit of a BVH OUTPUT\n"
    "  --precision P         fp32 (default) | fp16 | bf16 | int8 | w8a8: the network's weights (a reduced copy\n"
    "                        made on load, fp32 arithmetic, w8a8: int8 activations too and integer\n"
    "                        products; one frame at a time; README \"Measured\")\n";

NoiseVariant parse_variant(const std::string& s) {
  try {
    return kNoiseVariantNames.parse(s);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--corrupt: ") + e.what());
  }
}

// Mean joint position error (metres) of `a` against `truth`, over joints tracked in `a` (all
// joints when every confidence is 1), and how many joints that was.
double mean_position_error(const PoseSequence& a, const PoseSequence& truth, long* count) {
  double sum = 0;
  long n = 0;
  for (int f = 0; f < a.frames; ++f)
    for (int j = 0; j < kJointCount; ++j) {
      const std::size_t i = PoseSequence::at(f, j);
      if (a.confidence[i] <= 0) continue;
      sum += (a.position_m[i] - truth.position_m[i]).norm();
      ++n;
    }
  if (count != nullptr) *count = n;
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

// The output's format (--format, or the output's extension) and a BVH output's length unit.
enum class OutputFormat { kCsv, kBvh, kJson };
constexpr EnumNames<OutputFormat, 3> kOutputFormatNames{"format", {"csv", "bvh", "json"}};
enum class BvhUnits { kMetres, kCentimetres };
constexpr EnumNames<BvhUnits, 2> kBvhUnitNames{"unit", {"m", "cm"}};

// What the command line asks for, checked before any file is read: a wrong command line never
// waits for a model or a file.
struct DenoiseRequest {
  std::string out;
  OutputFormat format = OutputFormat::kCsv;
  Convention convention = Convention::kNative;
  FilterSettings filter;
  JointPolicy policy;
  MotionSourceOptions source_options;
  std::optional<NoiseVariant> variant;  // --corrupt
  long seed = 1;
  std::optional<ScaleMode> scale;
  BvhUnits bvh_out_units = BvhUnits::kMetres;
};

OutputFormat output_format(const Args& a, const std::string& out) {
  if (!a.has("--format")) {
    const std::string ext = lower_extension(out);  // ".csv"
    if (ext.size() > 1)
      if (const auto f = kOutputFormatNames.find(std::string_view(ext).substr(1))) return *f;
    throw UsageError("cannot tell the output format from '" + out + "'; give --format csv|bvh|json or a .csv, .bvh or .json name");
  }
  try {
    return kOutputFormatNames.parse(a.get("--format"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--format: ") + e.what());
  }
}

const std::vector<FilterSettings::Kind> kDenoiseFilters = {FilterSettings::Kind::kNone, FilterSettings::Kind::kSg, FilterSettings::Kind::kSgCausal,
                                                           FilterSettings::Kind::kOneEuro};

DenoiseRequest denoise_request_from_args(const Args& a) {
  DenoiseRequest r;
  r.out = a.required("--out");
  r.format = output_format(a, r.out);
  try {
    r.convention = a.has("--convention") ? parse_convention(a.get("--convention")) : Convention::kNative;
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--convention: ") + e.what());
  }
  if (r.format == OutputFormat::kBvh && r.convention != Convention::kNative)
    throw UsageError("--convention unity does not apply to BVH output (BVH is right-handed, y up: native)");
  if (a.has("--compare") && r.format != OutputFormat::kJson) throw UsageError("--compare needs JSON output (--format json or OUT.json)");
  r.filter = filter_settings_from_args(a, kDenoiseFilters, FilterSettings{});  // checked now; the model's filter is the fallback once loaded
  r.policy = joint_policy_from_args(a);
  r.source_options = motion_options(a);
  r.source_options.csv_convention = r.convention;
  if (a.has("--corrupt")) r.variant = parse_variant(a.get("--corrupt"));
  if (a.has("--seed") && !r.variant) throw UsageError("--seed is the seed of --corrupt; give --corrupt too");
  r.seed = a.get_int("--seed", 1, 0, limits::kMaxSeed);
  try {
    if (a.has("--scale")) r.scale = kScaleModeNames.parse(a.get("--scale"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--scale: ") + e.what());
  }
  a.fps(0);  // checked before any work
  const std::string units = a.get("--bvh-out-units", std::string(kBvhUnitNames.name(r.bvh_out_units)));
  const auto u = kBvhUnitNames.find(units);
  if (!u) throw UsageError("--bvh-out-units: expected " + kBvhUnitNames.alternatives() + ", got '" + units + "'");
  r.bvh_out_units = *u;
  return r;
}

// The source, in the native convention, at --fps if given; warns when its rate is not the
// model's, and refuses a --sg-window longer than the recording (rather than silently changing
// it; the default window is used as it is, shortened by the filter).
PoseSequence checked_source(const Args& a, const DenoiseRequest& r, const Denoiser& denoiser, const LoadedMotion& loaded) {
  const std::vector<std::string>& inputs = a.positional();
  PoseSequence source = loaded.sequence;
  if (source.frames < 1) throw InputError({inputs.back(), 0, 0}, "no frames to denoise");
  if (a.has("--fps")) source = resample(source, a.fps(0));
  // The network's window and the filters assume the model's rate: a recording at another one
  // still runs, with a warning that says how to match it.
  if (std::abs(source.fps - denoiser.fps()) > 1e-6 * denoiser.fps())
    std::fprintf(stderr, "posemend denoise: warning: the input runs at %g Hz, the model was trained at %g Hz; resample with --fps %g\n",
                 source.fps, denoiser.fps(), denoiser.fps());
  const FilterSettings& filter = r.filter;
  if (a.has("--sg-window") && (filter.kind == FilterSettings::Kind::kSg || filter.kind == FilterSettings::Kind::kSgCausal) &&
      filter.sg_window > source.frames)
    throw UsageError("--sg-window " + std::to_string(filter.sg_window) + " is longer than the recording (" +
                     std::to_string(source.frames) + " frames), expected at most " + std::to_string(source.frames));
  return source;
}

// Writes the output in its format; returns what the summary line adds about it.
std::string write_denoised(const Args& a, const DenoiseRequest& r, const LoadedMotion& loaded, const PoseSequence& input,
                           const PoseSequence& output, const PoseSequence* ground_truth) {
  // A sensor's CSV output goes back into its camera frame (the MSR frame: x and z turned back).
  if (r.format == OutputFormat::kCsv && output_in_sensor_frame(a, loaded)) {
    write_pose_csv(to_camera_frame(output, *loaded.points), r.out, r.convention, loaded.points->source);
    return "; in the " + loaded.points->source + " camera frame";
  }
  if (r.format == OutputFormat::kCsv) {
    write_pose_csv(output, r.out, r.convention);
    return "";
  }
  if (r.format == OutputFormat::kBvh) {
    Kinect17BvhOptions bo;
    bo.units_per_metre = r.bvh_out_units == BvhUnits::kCentimetres ? 100.0 : 1.0;
    const Kinect17Bvh fit = kinect17_to_bvh(output, bo);
    write_bvh_file(fit.bvh, r.out);
    return strprintf("; BVH (%s, ZYX) reproduces the denoised joints to mean %.2f mm, max %.2f mm",
                     r.bvh_out_units == BvhUnits::kCentimetres ? "centimetres" : "metres", fit.mean_error_m * 1e3, fit.max_error_m * 1e3);
  }
  const PoseSequence out_c = with_convention(output, r.convention);
  const PoseSequence in_c = with_convention(input, r.convention);
  PoseSequence truth_c;
  if (ground_truth != nullptr) truth_c = with_convention(*ground_truth, r.convention);
  const bool compare = a.has("--compare");
  const nlohmann::json doc =
      viewer_json(out_c, compare ? &in_c : nullptr, compare && ground_truth != nullptr ? &truth_c : nullptr, &in_c, r.convention);
  write_file_atomically(r.out, doc.dump() + "\n");
  return "";
}

}  // namespace

int run_denoise(int argc, char** argv) {
  std::vector<std::string> options = {"--model", "--out",   "--format", "--filter", "--sg-window",  "--sg-order",
                                      "--min-cutoff", "--beta", "--d-cutoff", "--scale", "--convention", "--corrupt",
                                      "--seed", "--fps", "--bvh-out-units", "--apply", "--apply-threshold", "--precision"};
  for (const auto& o : motion_value_options()) options.push_back(o);
  const Args a(argc, argv, options, {"--compare", "--strict"});
  if (a.help()) {
    std::fputs(kDenoiseHelp, stdout);
    std::fputs(kModelOptionHelp, stdout);
    std::fputs(kDenoiseHelpOptions, stdout);
    std::fputs((savgol_options_help(24) + one_euro_options_help(24) + joint_policy_options_help(24)).c_str(), stdout);
    std::fputs(kDenoiseHelpTail, stdout);
    std::fputs(kMotionInputHelp, stdout);
    return 0;
  }
  const std::vector<std::string>& inputs = a.positional();
  if (inputs.empty()) throw UsageError("no input, expected SKELETON.asf MOTION.amc, MOTION.bvh, POSES.csv or a sensor recording");
  DenoiseRequest r = denoise_request_from_args(a);

  // The input's format (its first bytes only), before the model: a sensor recording cannot be corrupted.
  const MotionFormat format = detect_motion_format(inputs, r.source_options);
  r.source_options.format = format;
  const bool clean_format = format == MotionFormat::kAsf || format == MotionFormat::kBvh || format == MotionFormat::kCsv;
  if (r.variant && !clean_format)
    throw UsageError("--corrupt needs a clean source (ASF/AMC, BVH or CSV); a sensor recording (" + std::string(kMotionFormatNames.name(format)) +
                     ") is a real, already noisy one");
  const WeightPrecision precision = precision_from_args(a);
  const Denoiser denoiser = Denoiser::load(model_path_from_args(a, "denoise"), precision, WeightUse::kEverywhere);
  // Without --filter: the model's own filter, else centred Savitzky-Golay (the paper's).
  bool model_filter = false;
  r.filter = model_filter_from_args(a, kDenoiseFilters, denoiser.formulation(), FilterSettings::Kind::kSg, &model_filter);
  PipelineSettings settings = denoiser.pipeline();
  if (r.scale) settings.scale = *r.scale;
  const LoadedMotion loaded = load_any_motion(inputs, r.source_options);
  for (const auto& w : loaded.warnings) std::fprintf(stderr, "%s\n", w.c_str());
  const PoseSequence source = checked_source(a, r, denoiser, loaded);

  // The input the model sees, and the ground truth when there is one.
  PoseSequence input = source;
  const PoseSequence* ground_truth = nullptr;
  if (r.variant) {
    corrupt_sequence_world(source, input, WorldNoiseParams{}, *r.variant, static_cast<std::uint64_t>(r.seed));
    ground_truth = &source;
  }
  const PoseSequence output = denoiser.denoise(input, r.filter, &settings, r.policy);
  const std::string extra = write_denoised(a, r, loaded, input, output, ground_truth);
  std::printf("%s: %d frames at %g Hz (%s), filter %s, scale %s, network applied to %s joints -> %s (%s%s)%s\n",
              source.name.c_str(), output.frames, output.fps, std::string(kMotionFormatNames.name(loaded.format)).c_str(), (std::string(kFilterNames.name(r.filter.kind)) + (model_filter ? " (the model's)" : "")).c_str(),
              std::string(kScaleModeNames.name(settings.scale)).c_str(), r.policy.describe().c_str(), r.out.c_str(), std::string(kOutputFormatNames.name(r.format)).c_str(),
              r.format == OutputFormat::kBvh ? "" : (std::string(", ") + convention_name(r.convention) + " convention").c_str(), extra.c_str());
  if (ground_truth != nullptr) {
    long n_in = 0;
    const double e_in = mean_position_error(input, *ground_truth, &n_in);
    const double e_out = mean_position_error(output, *ground_truth, nullptr);
    std::printf("against the clean source: input %.1f mm (tracked joints), output %.1f mm (all joints), mean joint position error\n",
                e_in * 1e3, e_out * 1e3);
  }
  return 0;
}

}  // namespace posemend::cli
