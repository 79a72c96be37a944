#include "train/prepare.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

#include "core/text.h"
#include "infer/settings_json.h"
#include "mocap/augment.h"
#include "mocap/motion_source.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"
#include "train/noise_config.h"
#include "train/prepared_file.h"

namespace posemend {

namespace {

// A relative sensor_file: as given if it exists, else beside the folder that holds the config
// (configs/prepare_sensor.json names configs/noise/... from the checkout's root).
std::string resolve_sensor_file(const std::string& path, const std::string& config_file) {
  namespace fs = std::filesystem;
  if (fs::path(path).is_absolute() || fs::exists(path)) return path;
  const fs::path beside = fs::path(config_file).parent_path().parent_path() / path;
  return fs::exists(beside) ? beside.string() : path;
}

void read_augment(ConfigNode a, AugmentConfig& g) {
  g.mirror = a.boolean("mirror", g.mirror, "add left/right mirrored copies of the training trials");
  g.bone_scale = a.number("bone_scale", g.bone_scale, "scale each bone by a factor uniform in [1 - x, 1 + x] per copy (0 = off)", 0, 0.5);
  const std::vector<double> speed =
      a.numbers("speed", {g.speed_min, g.speed_max}, "playback speed range [min, max] of the copies ([1, 1] = off; e.g. [0.8, 1.25])");
  if (speed.size() != 2 || !(speed[0] > 0) || !(speed[1] >= speed[0]) || speed[1] > 10)
    a.fail("speed", "expected [min, max] with 0 < min <= max <= 10");
  g.speed_min = speed[0];
  g.speed_max = speed[1];
  g.copies = static_cast<int>(a.integer("copies", g.copies, "augmented copies per training trial when any augmentation is on", 1, 16));
  g.position_rotations = a.boolean("position_rotations", g.position_rotations,
                                   "the copies' rotations derived from their positions, as a position-only sensor (Kinect, MSR) reports "
                                   "them (the sensor variant's from its noisy positions)");
  a.finish();
}

}  // namespace

PrepareConfig PrepareConfig::from_json(const nlohmann::json* j, const std::string& file, ConfigReference* reference) {
  PrepareConfig c;
  ConfigNode root(j, file, "", reference);
  c.fps = root.number("fps", c.fps, "frame rate the trials are resampled to (CMU is 120 Hz, Kinect sensors 30)", 1, 1000);
  {
    ConfigNode p = root.child("pipeline");
    c.pipeline = read_pipeline_settings(p);
    p.finish();
  }
  {
    ConfigNode n = root.child("noise");
    c.seed = static_cast<std::uint64_t>(n.integer("seed", static_cast<long>(c.seed), "seed of the counter-based noise", 0));
    read_noise_params(n, c.noise);
    c.noise_model = read_enum(n, "model", c.noise_model, kNoiseModelNames,
                              "paper: the paper's variants only; sensor: also /features/sensor from the sensor noise model");
    c.sensor_file = n.string("sensor_file", "configs/noise/kinect_v1_msr_2026-12.json",
                             "the sensor model's parameters (posemend fit-noise); relative: to the working folder, else to the "
                             "folder above the config's");
    if (c.noise_model == NoiseModel::kSensor) {
      c.sensor_file = resolve_sensor_file(c.sensor_file, file);
      c.sensor = read_sensor_noise_file(c.sensor_file);
    }
    n.finish();
  }
  read_augment(root.child("augment"), c.augment);
  {
    ConfigNode s = root.child("split");
    c.split_mode = read_enum(s, "mode", c.split_mode, kSplitModeNames,
                             "default split: held-out subjects, or the paper's random frames (leaks neighbours)");
    c.test_subjects = s.strings("test_subjects", c.test_subjects, "subjects held out for testing");
    c.random_test_fraction = s.number("random_test_fraction", c.random_test_fraction, "test share of the random-frames split", 0, 1);
    s.finish();
  }
  c.mapping = root.string("mapping", c.mapping, "skeleton mapping file (empty: configs/skeletons/cmu_asf.tsv)");
  root.finish();
  c.resolved = nlohmann::json::object();
  c.resolved["fps"] = c.fps;
  c.resolved["pipeline"] = pipeline_settings_to_json(c.pipeline);
  c.resolved["noise"] = noise_params_to_json(c.noise);
  c.resolved["noise"]["seed"] = c.seed;
  if (c.noise_model != NoiseModel::kPaper) {  // only when on, so the default file keeps its bytes
    c.resolved["noise"]["model"] = kNoiseModelNames.name(c.noise_model);
    c.resolved["noise"]["sensor_file"] = c.sensor_file;
  }
  if (c.augment.any())
    c.resolved["augment"] = {{"mirror", c.augment.mirror},
                             {"bone_scale", c.augment.bone_scale},
                             {"speed", {c.augment.speed_min, c.augment.speed_max}},
                             {"copies", c.augment.copies}};
  if (c.augment.position_rotations) c.resolved["augment"]["position_rotations"] = true;  // older files keep their bytes
  c.resolved["split"] = {{"mode", kSplitModeNames.name(c.split_mode)}, {"test_subjects", c.test_subjects}, {"random_test_fraction", c.random_test_fraction}};
  c.resolved["mapping"] = c.mapping;
  return c;
}

double mean_absolute_error(const std::vector<float>& a, const std::vector<float>& b) {
  POSEMEND_CHECK(a.size() == b.size(), "sizes differ");
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += std::abs(static_cast<double>(a[i]) - static_cast<double>(b[i]));
  return a.empty() ? 0.0 : s / static_cast<double>(a.size());
}

std::string file_hash(const std::string& path) {
  const std::string data = read_text_file(path);
  std::uint64_t h = 1469598103934665603ull;
  for (const char c : data) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

namespace {

// One encoded sequence with what the file keeps of it.
struct EncodedPart {
  EncodedSequence encoded;
  std::vector<float> sensor;            // frames x 112 when the sensor noise is on
  std::vector<std::uint16_t> sensor_occluded;
  std::string augmentation;             // "" for an original
};

struct TrialResult {
  bool ok = false;
  bool test = false;
  std::string error;
  std::vector<std::string> warnings;
  int source_frames = 0;
  EncodedPart original;
  std::vector<EncodedPart> copies;      // augmented copies (training trials only)
  std::string amc_hash, asf_hash;
};

// What a position-only sensor reports for a corrupted sequence: every rotation derived from the
// noisy positions, a lost joint's the Kinect's identity, the waist's the clean one (the sensor
// variant is encoded in the clean sequence's frame).
void derive_sensor_rotations(const PoseSequence& clean, PoseSequence& noisy) {
  rotations_from_positions(noisy);
  for (int f = 0; f < noisy.frames; ++f) {
    for (int j = 1; j < kJointCount; ++j)
      if (noisy.confidence[PoseSequence::at(f, j)] <= 0) noisy.rotation[PoseSequence::at(f, j)] = Quat::Identity();
    noisy.rotation[PoseSequence::at(f, kWaist)] = clean.rotation[PoseSequence::at(f, kWaist)];
  }
}

// The sensor variant of one world sequence: corrupted by the sensor model, encoded with the clean
// sequence's waist and scale (only the joints relative to it carry the noise). With
// `position_rotations` the rotations are the noisy positions' (derive_sensor_rotations).
void encode_sensor(const PoseSequence& clean, const PrepareConfig& c, std::uint64_t key, bool position_rotations, EncodedPart& part) {
  PoseSequence noisy;
  corrupt_sequence_sensor(clean, noisy, c.sensor, c.seed, key);
  if (position_rotations) derive_sensor_rotations(clean, noisy);
  const EncodedSequence& enc = part.encoded;
  part.sensor.assign(static_cast<std::size_t>(enc.frames) * kFeatureCount, 0.0f);
  part.sensor_occluded.assign(static_cast<std::size_t>(enc.frames), 0);
  std::array<Vec3, kJointCount> pos;
  for (int f = 0; f < enc.frames; ++f) {
    const std::size_t a = PoseSequence::at(f, 0);
    std::copy_n(noisy.position_m.begin() + static_cast<long>(a), kJointCount, pos.begin());
    pos[kWaist] = clean.position_m[a];  // the waist rotation is never touched by the noise
    part.sensor_occluded[static_cast<std::size_t>(f)] =
        encode_frame(pos.data(), noisy.rotation.data() + a, noisy.confidence.data() + a, enc.transforms[static_cast<std::size_t>(f)].scale_m,
                     c.pipeline.alignment, part.sensor.data() + static_cast<std::size_t>(f) * kFeatureCount, nullptr);
  }
}

// Augmented copy `k` of a trial: mirror (even copies), bone scaling, speed, position-derived
// rotations; keyed on the trial.
PoseSequence augment_copy(const PoseSequence& seq, const AugmentConfig& g, std::uint64_t seed, std::uint64_t key, int k,
                          std::string& what) {
  PoseSequence out = seq;
  char buf[64];
  if (g.mirror && k % 2 == 0) {
    out = mirror_left_right(out);
    what += "mirror ";
  }
  if (g.speed_min != 1 || g.speed_max != 1) {
    noise_rng::Generator gen(noise_rng::key(seed, key, 22));
    // Uniform in log speed, so 0.8x and 1.25x are equally likely.
    const double speed = std::exp(std::log(g.speed_min) + gen.uniform() * (std::log(g.speed_max) - std::log(g.speed_min)));
    out = change_speed(out, speed);
    std::snprintf(buf, sizeof buf, "speed=%.4f ", speed);
    what += buf;
  }
  if (g.bone_scale > 0) {
    out = scale_bones(out, draw_bone_factors(g.bone_scale, seed, key));
    std::snprintf(buf, sizeof buf, "bones=%g ", g.bone_scale);
    what += buf;
  }
  if (g.position_rotations) {
    rotations_from_positions(out);
    what += "position-rotations ";
  }
  return out;
}

std::uint64_t sequence_key(std::size_t trial, int copy) { return static_cast<std::uint64_t>(trial) * 64 + static_cast<std::uint64_t>(copy); }

void read_trial(const CmuTrial& trial, std::size_t index, const PrepareConfig& config, const MotionSourceOptions& opts, TrialResult& r) {
  LoadedMotion m = load_motion({trial.asf, trial.amc}, opts);
  r.warnings = m.warnings;
  r.source_frames = m.sequence.frames;
  const PoseSequence seq = resample(m.sequence, config.fps);
  const bool sensor = config.noise_model == NoiseModel::kSensor;
  r.original.encoded = encode_sequence(seq, config.pipeline);
  if (sensor) encode_sensor(seq, config, sequence_key(index, 0), false, r.original);
  for (const auto& s : config.test_subjects) r.test = r.test || s == trial.subject;
  if (config.augment.any() && !r.test)
    for (int k = 0; k < config.augment.copies; ++k) {
      EncodedPart part;
      const PoseSequence aug = augment_copy(seq, config.augment, config.seed, sequence_key(index, k + 1), k, part.augmentation);
      part.augmentation += "of " + trial.name;
      part.encoded = encode_sequence(aug, config.pipeline);
      if (sensor) encode_sensor(aug, config, sequence_key(index, k + 1), config.augment.position_rotations, part);
      r.copies.push_back(std::move(part));
    }
  r.amc_hash = file_hash(trial.amc);
  r.asf_hash = file_hash(trial.asf);
  r.ok = true;
}

// Appends one encoded sequence (an original, or an augmented copy of original `source_index`) to
// what the file holds per row and per sequence; frees the part as it goes.
void append_part(PreparedArrays& a, const CmuTrial& trial, const TrialResult& r, EncodedPart& part, std::int64_t source_index) {
  const auto seq_index = static_cast<std::int32_t>(a.names.size());
  const EncodedSequence& enc = part.encoded;
  a.names.push_back(part.augmentation.empty() ? trial.name : trial.name + "+aug" + std::to_string(seq_index));
  a.subjects.push_back(trial.subject);
  a.amc_hashes.push_back(r.amc_hash);
  a.asf_hashes.push_back(r.asf_hash);
  a.augmentation.push_back(part.augmentation);
  a.source.push_back(source_index < 0 ? seq_index : source_index);
  a.starts.push_back(static_cast<std::int64_t>(a.row_frame.size()));
  a.lengths.push_back(enc.frames);
  a.sequence_scale_m.push_back(enc.frames > 0 ? enc.transforms[0].scale_m : 0.0);
  int subject_number = -1;
  try {
    subject_number = std::stoi(trial.subject);
  } catch (const std::exception&) {
    subject_number = -1;  // a non-numeric subject folder: see /sequences/subject
  }
  for (int f = 0; f < enc.frames; ++f) {
    a.row_sequence.push_back(seq_index);
    a.row_frame.push_back(f);
    a.row_subject.push_back(subject_number);
    const FrameTransform& t = enc.transforms[static_cast<std::size_t>(f)];
    a.row_scale_m.push_back(t.scale_m);
    a.waist_position_m.insert(a.waist_position_m.end(), {t.waist_position_m.x(), t.waist_position_m.y(), t.waist_position_m.z()});
    a.waist_rotation.insert(a.waist_rotation.end(), {t.waist_rotation.x(), t.waist_rotation.y(), t.waist_rotation.z(), t.waist_rotation.w()});
    a.waist_residual.insert(a.waist_residual.end(), {t.waist_residual.x(), t.waist_residual.y(), t.waist_residual.z(), t.waist_residual.w()});
    a.split_subject.push_back(r.test && part.augmentation.empty() ? 1 : 0);
  }
  a.clean.insert(a.clean.end(), enc.features.begin(), enc.features.end());
  a.sensor.insert(a.sensor.end(), part.sensor.begin(), part.sensor.end());
  a.occluded_sensor.insert(a.occluded_sensor.end(), part.sensor_occluded.begin(), part.sensor_occluded.end());
  part = {};  // free as we go
}

// The attributes of a file made with `config`.
PreparedAttributes prepared_attributes(const PrepareConfig& config, const PrepareSummary& sum) {
  PreparedAttributes t;
  t.fps = config.fps;
  t.pipeline = config.pipeline;
  t.default_split = kDataSplitNames.name(config.split_mode);
  PreparedProvenance& p = t.provenance.emplace();
  p.noise_json = config.resolved["noise"].dump();
  p.seed = static_cast<std::int64_t>(config.seed);
  p.config_json = config.resolved.dump();
  p.mae_occlusions = sum.mae_occlusions;
  p.mae_displacements = sum.mae_displacements;
  p.mae_both = sum.mae_both;
  p.trials_skipped = sum.skipped;
  if (config.noise_model == NoiseModel::kSensor) {
    p.sensor_noise_json = sensor_noise_to_json(config.sensor).dump();
    p.mae_sensor = sum.mae_sensor;
  }
  if (config.augment.any()) p.augment_json = config.resolved["augment"].dump();
  return t;
}

// The paper's three variants (keyed on the global row index) and its random split, in which the
// augmented rows (from `original_rows` on) are training rows too, from `a.clean`.
void paper_variants(PreparedArrays& a, std::size_t original_rows, const PrepareConfig& config) {
  const std::vector<float>& clean = a.clean;
  const std::size_t n = clean.size() / kFeatureCount;
  a.split_random_frames.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    noise_rng::Generator g(noise_rng::key(config.seed, i, 99));
    a.split_random_frames[i] = g.uniform() < config.random_test_fraction && i < original_rows ? 1 : 0;
  }
  a.occlusions.resize(clean.size());
  a.displacements.resize(clean.size());
  a.both.resize(clean.size());
  std::vector<RowCorruption> occ_masks(n), both_masks(n);
  const std::size_t chunk = 4096;
#pragma omp parallel for schedule(static)
  for (std::size_t first = 0; first < n; first += chunk) {
    const std::size_t rows = std::min(chunk, n - first);
    const std::size_t at = first * kFeatureCount, len = rows * kFeatureCount;
    const std::span<const float> in(clean.data() + at, len);
    corrupt_rows(in, std::span<float>(a.occlusions.data() + at, len), first, config.noise, NoiseVariant::kOcclusions, config.seed,
                 std::span<RowCorruption>(occ_masks.data() + first, rows));
    corrupt_rows(in, std::span<float>(a.displacements.data() + at, len), first, config.noise, NoiseVariant::kDisplacements, config.seed);
    corrupt_rows(in, std::span<float>(a.both.data() + at, len), first, config.noise, NoiseVariant::kBoth, config.seed,
                 std::span<RowCorruption>(both_masks.data() + first, rows));
  }
  a.occluded.resize(n);
  a.occluded_both.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    a.occluded[i] = occ_masks[i].occluded;
    a.occluded_both[i] = both_masks[i].occluded;
  }
}

}  // namespace

PrepareSummary prepare_dataset(const std::string& cmu_dir, const std::string& out_path, const PrepareConfig& config,
                               const std::string& mapping_dir, bool progress) {
  const auto t0 = std::chrono::steady_clock::now();
  config.noise.validate();
  if (config.noise_model == NoiseModel::kSensor) config.sensor.validate();
  const std::vector<CmuTrial> trials = find_cmu_trials(cmu_dir);
  MotionSourceOptions opts;
  opts.mapping_dir = mapping_dir;
  opts.mapping_file = config.mapping;
  const bool tty = progress && ::isatty(2) != 0;

  // Trials are independent: read, encode, corrupt and augment them in parallel, keep them in
  // order (every draw is keyed on the trial's index, not on the thread).
  std::vector<TrialResult> results(trials.size());
  int done = 0;
#pragma omp parallel for schedule(dynamic, 1)
  for (std::size_t i = 0; i < trials.size(); ++i) {
    try {
      read_trial(trials[i], i, config, opts, results[i]);
    } catch (const std::exception& e) {
      results[i].ok = false;
      results[i].error = e.what();
    }
#pragma omp critical
    {
      ++done;
      if (tty) std::fprintf(stderr, "\rprepare: %d/%zu trials read", done, trials.size());
      else if (progress && (done % 50 == 0 || done == static_cast<int>(trials.size())))
        std::fprintf(stderr, "prepare: %d/%zu trials read\n", done, trials.size());
    }
  }
  if (tty) std::fprintf(stderr, "\n");

  PrepareSummary sum;
  PreparedArrays a;
  std::vector<std::int64_t> original_index(trials.size(), -1);
  for (std::size_t i = 0; i < trials.size(); ++i) {
    TrialResult& r = results[i];
    for (auto& w : r.warnings) sum.warnings.push_back(w);
    if (!r.ok) {
      sum.warnings.push_back("skipped trial " + trials[i].name + ": " + r.error);
      ++sum.skipped;
      continue;
    }
    ++sum.trials;
    sum.source_frames += r.source_frames;
    original_index[i] = static_cast<std::int64_t>(a.names.size());
    append_part(a, trials[i], r, r.original, -1);
  }
  if (sum.trials == 0) throw InputError({cmu_dir, 0, 0}, "no trial could be read (" + std::to_string(sum.skipped) + " skipped)");
  const long original_rows = static_cast<long>(a.rows());
  // Augmented copies after every original, so the originals keep their rows (and paper noise).
  for (std::size_t i = 0; i < trials.size(); ++i)
    for (EncodedPart& part : results[i].copies) {
      append_part(a, trials[i], results[i], part, original_index[i]);
      ++sum.augmented_sequences;
    }
  results.clear();
  if (!config.augment.any()) {  // the provenance of copies only when there are copies (older files keep their layout)
    a.augmentation.clear();
    a.source.clear();
  }
  sum.rows = static_cast<long>(a.rows());
  sum.augmented_rows = sum.rows - original_rows;
  for (auto s : a.split_subject) sum.test_rows += s;

  paper_variants(a, static_cast<std::size_t>(original_rows), config);
  sum.mae_occlusions = mean_absolute_error(a.clean, a.occlusions);
  sum.mae_displacements = mean_absolute_error(a.clean, a.displacements);
  sum.mae_both = mean_absolute_error(a.clean, a.both);
  if (config.noise_model == NoiseModel::kSensor) sum.mae_sensor = mean_absolute_error(a.clean, a.sensor);
  write_prepared_file(out_path, a, prepared_attributes(config, sum));
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace posemend
