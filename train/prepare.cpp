#include "train/prepare.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

#include "infer/h5.h"
#include "mocap/motion_source.h"
#include "mocap/pose_csv.h"
#include "mocap/text.h"

namespace posemend {

PrepareConfig PrepareConfig::from_json(const nlohmann::json* j, const std::string& file, ConfigReference* reference) {
  PrepareConfig c;
  ConfigNode root(j, file, "", reference);
  c.fps = root.number("fps", c.fps, "frame rate the trials are resampled to (CMU is 120 Hz, Kinect sensors 30)", 1, 1000);
  {
    ConfigNode p = root.child("pipeline");
    c.pipeline.alignment = p.choice("alignment", "full", {"full", "heading"}, "remove the whole waist rotation or only its heading") ==
                                   "full"
                               ? WaistAlignment::kFull
                               : WaistAlignment::kHeading;
    c.pipeline.scale = p.choice("scale", "first-frame", {"first-frame", "running-median"},
                                "bone-length scale: the first frame's mean (the paper) or the running median") == "first-frame"
                           ? ScaleMode::kFirstFrame
                           : ScaleMode::kRunningMedian;
    p.finish();
  }
  {
    ConfigNode n = root.child("noise");
    c.seed = static_cast<std::uint64_t>(n.integer("seed", static_cast<long>(c.seed), "seed of the counter-based noise", 0));
    ConfigNode o = n.child("occlusion");
    c.noise.occlusion_prob = o.number("prob", c.noise.occlusion_prob, "probability that a pose has occluded joints", 0, 1);
    c.noise.occluded_min = static_cast<int>(o.integer("min_joints", c.noise.occluded_min, "fewest occluded joints in such a pose", 0, 16));
    c.noise.occluded_max = static_cast<int>(o.integer("max_joints", c.noise.occluded_max, "most occluded joints in such a pose", 0, 16));
    if (c.noise.occluded_max < c.noise.occluded_min) o.fail("max_joints", "expected max_joints >= min_joints");
    o.finish();
    ConfigNode d = n.child("displacement");
    c.noise.displacement_prob = d.number("prob", c.noise.displacement_prob, "per-joint probability of a displacement", 0, 1);
    c.noise.sigma = d.number("sigma", c.noise.sigma, "std of the position displacement, normalised feature units", 0, 10);
    c.noise.sigma_rot_rad =
        d.number("sigma_rot_deg", c.noise.sigma_rot_rad * 180 / M_PI, "std of a random rotation per displaced joint, degrees", 0, 180) *
        M_PI / 180;
    d.finish();
    n.finish();
  }
  {
    ConfigNode s = root.child("split");
    c.split_mode = s.choice("mode", c.split_mode, {"subject", "random-frames"},
                            "default split: held-out subjects, or the paper's random frames (leaks neighbours)");
    c.test_subjects = s.strings("test_subjects", c.test_subjects, "subjects held out for testing");
    c.random_test_fraction = s.number("random_test_fraction", c.random_test_fraction, "test share of the random-frames split", 0, 1);
    s.finish();
  }
  c.mapping = root.string("mapping", c.mapping, "skeleton mapping file (empty: configs/skeletons/cmu_asf.tsv)");
  root.finish();
  c.resolved = nlohmann::json::object();
  c.resolved["fps"] = c.fps;
  c.resolved["pipeline"] = {{"alignment", c.pipeline.alignment == WaistAlignment::kFull ? "full" : "heading"},
                            {"scale", c.pipeline.scale == ScaleMode::kFirstFrame ? "first-frame" : "running-median"}};
  c.resolved["noise"] = {{"seed", c.seed},
                         {"occlusion", {{"prob", c.noise.occlusion_prob}, {"min_joints", c.noise.occluded_min}, {"max_joints", c.noise.occluded_max}}},
                         {"displacement",
                          {{"prob", c.noise.displacement_prob}, {"sigma", c.noise.sigma}, {"sigma_rot_deg", c.noise.sigma_rot_rad * 180 / M_PI}}}};
  c.resolved["split"] = {{"mode", c.split_mode}, {"test_subjects", c.test_subjects}, {"random_test_fraction", c.random_test_fraction}};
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

struct TrialResult {
  bool ok = false;
  std::string error;
  std::vector<std::string> warnings;
  int source_frames = 0;
  EncodedSequence encoded;
  std::string amc_hash, asf_hash;
};

}  // namespace

PrepareSummary prepare_dataset(const std::string& cmu_dir, const std::string& out_path, const PrepareConfig& config,
                               const std::string& mapping_dir, bool progress) {
  const auto t0 = std::chrono::steady_clock::now();
  config.noise.validate();
  const std::vector<CmuTrial> trials = find_cmu_trials(cmu_dir);
  MotionSourceOptions opts;
  opts.mapping_dir = mapping_dir;
  opts.mapping_file = config.mapping;
  const bool tty = progress && ::isatty(2) != 0;

  // Trials are independent: read and encode them in parallel, keep them in order.
  std::vector<TrialResult> results(trials.size());
  int done = 0;
#pragma omp parallel for schedule(dynamic, 1)
  for (std::size_t i = 0; i < trials.size(); ++i) {
    TrialResult& r = results[i];
    try {
      LoadedMotion m = load_motion({trials[i].asf, trials[i].amc}, opts);
      r.warnings = m.warnings;
      r.source_frames = m.sequence.frames;
      const PoseSequence seq = resample(m.sequence, config.fps);
      r.encoded = encode_sequence(seq, config.pipeline);
      r.amc_hash = file_hash(trials[i].amc);
      r.asf_hash = file_hash(trials[i].asf);
      r.ok = true;
    } catch (const std::exception& e) {
      r.error = e.what();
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
  std::vector<std::string> names, subjects, amc_hashes, asf_hashes;
  std::vector<std::int64_t> starts, lengths;
  std::vector<std::int32_t> row_sequence, row_frame, row_subject;
  std::vector<double> sequence_scale;
  std::vector<float> clean;
  std::vector<double> scale, waist_pos, waist_rot, waist_res;
  std::vector<std::uint8_t> split_subject;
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
    const auto seq_index = static_cast<std::int32_t>(names.size());
    names.push_back(trials[i].name);
    subjects.push_back(trials[i].subject);
    amc_hashes.push_back(r.amc_hash);
    asf_hashes.push_back(r.asf_hash);
    starts.push_back(static_cast<std::int64_t>(row_frame.size()));
    lengths.push_back(r.encoded.frames);
    sequence_scale.push_back(r.encoded.frames > 0 ? r.encoded.transforms[0].scale_m : 0.0);
    int subject_number = -1;
    try {
      subject_number = std::stoi(trials[i].subject);
    } catch (const std::exception&) {
      subject_number = -1;  // a non-numeric subject folder: see /sequences/subject
    }
    bool test = false;
    for (const auto& s : config.test_subjects) test = test || s == trials[i].subject;
    for (int f = 0; f < r.encoded.frames; ++f) {
      row_sequence.push_back(seq_index);
      row_frame.push_back(f);
      row_subject.push_back(subject_number);
      const FrameTransform& t = r.encoded.transforms[static_cast<std::size_t>(f)];
      scale.push_back(t.scale_m);
      waist_pos.insert(waist_pos.end(), {t.waist_position_m.x(), t.waist_position_m.y(), t.waist_position_m.z()});
      waist_rot.insert(waist_rot.end(), {t.waist_rotation.x(), t.waist_rotation.y(), t.waist_rotation.z(), t.waist_rotation.w()});
      waist_res.insert(waist_res.end(), {t.waist_residual.x(), t.waist_residual.y(), t.waist_residual.z(), t.waist_residual.w()});
      split_subject.push_back(test ? 1 : 0);
    }
    clean.insert(clean.end(), r.encoded.features.begin(), r.encoded.features.end());
    r.encoded = {};  // free as we go
  }
  if (sum.trials == 0) throw InputError({cmu_dir, 0, 0}, "no trial could be read (" + std::to_string(sum.skipped) + " skipped)");
  const std::size_t n = row_frame.size();
  sum.rows = static_cast<long>(n);
  for (auto s : split_subject) sum.test_rows += s;

  // The paper's split: individual frames at random (seeded, counter-based like the noise).
  std::vector<std::uint8_t> split_random(n);
  for (std::size_t i = 0; i < n; ++i) {
    noise_rng::Generator g(noise_rng::key(config.seed, i, 99));
    split_random[i] = g.uniform() < config.random_test_fraction ? 1 : 0;
  }

  // The three corrupted variants, keyed on the global row index.
  std::vector<float> occ(clean.size()), disp(clean.size()), both(clean.size());
  std::vector<RowCorruption> occ_masks(n), both_masks(n);
  const std::size_t chunk = 4096;
#pragma omp parallel for schedule(static)
  for (std::size_t first = 0; first < n; first += chunk) {
    const std::size_t rows = std::min(chunk, n - first);
    const std::size_t a = first * kFeatureCount, len = rows * kFeatureCount;
    const std::span<const float> in(clean.data() + a, len);
    corrupt_rows(in, std::span<float>(occ.data() + a, len), first, config.noise, NoiseVariant::kOcclusions, config.seed,
                 std::span<RowCorruption>(occ_masks.data() + first, rows));
    corrupt_rows(in, std::span<float>(disp.data() + a, len), first, config.noise, NoiseVariant::kDisplacements, config.seed);
    corrupt_rows(in, std::span<float>(both.data() + a, len), first, config.noise, NoiseVariant::kBoth, config.seed,
                 std::span<RowCorruption>(both_masks.data() + first, rows));
  }
  sum.mae_occlusions = mean_absolute_error(clean, occ);
  sum.mae_displacements = mean_absolute_error(clean, disp);
  sum.mae_both = mean_absolute_error(clean, both);
  std::vector<std::uint16_t> occluded(n), occluded_both(n);
  for (std::size_t i = 0; i < n; ++i) {
    occluded[i] = occ_masks[i].occluded;
    occluded_both[i] = both_masks[i].occluded;
  }

  // Write to a temporary name, rename when complete.
  const std::string tmp = out_path + ".tmp." + std::to_string(::getpid());
  try {
    h5::File f = h5::File::create(tmp);
    const hsize_t rows = n;
    f.create_group("/features");
    f.write("/features/clean", clean, {rows, kFeatureCount}, true);
    f.write("/features/occlusions", occ, {rows, kFeatureCount}, true);
    f.write("/features/displacements", disp, {rows, kFeatureCount}, true);
    f.write("/features/both", both, {rows, kFeatureCount}, true);
    f.create_group("/rows");
    f.write("/rows/sequence", row_sequence, {rows});
    f.write("/rows/frame", row_frame, {rows});
    f.write("/rows/subject", row_subject, {rows});
    f.write("/rows/scale_m", scale, {rows});
    f.write("/rows/waist_position_m", waist_pos, {rows, 3});
    f.write("/rows/waist_rotation", waist_rot, {rows, 4});
    f.write("/rows/waist_residual", waist_res, {rows, 4});
    f.write("/rows/occluded", occluded, {rows});
    f.write("/rows/occluded_both", occluded_both, {rows});
    f.create_group("/splits");
    f.write("/splits/subject", split_subject, {rows});
    f.write("/splits/random_frames", split_random, {rows});
    f.create_group("/sequences");
    f.write_strings("/sequences/name", names);
    f.write_strings("/sequences/subject", subjects);
    f.write_strings("/sequences/amc_hash", amc_hashes);
    f.write_strings("/sequences/asf_hash", asf_hashes);
    f.write("/sequences/start", starts, {starts.size()});
    f.write("/sequences/length", lengths, {lengths.size()});
    f.write("/sequences/scale_m", sequence_scale, {sequence_scale.size()});
    std::string joints;
    for (int j = 1; j < kJointCount; ++j) {
      if (j > 1) joints += ',';
      joints += kJointNames[static_cast<std::size_t>(j)];
    }
    f.set_attribute("/", "format", std::string("posemend-prepared"));
    f.set_attribute("/", "format_version", static_cast<std::int64_t>(kPreparedFormatVersion));
    f.set_attribute("/", "feature_layout_version", static_cast<std::int64_t>(kFeatureLayoutVersion));
    f.set_attribute("/", "joint_names", joints);
    f.set_attribute("/", "fps", config.fps);
    f.set_attribute("/", "alignment", config.resolved["pipeline"]["alignment"].get<std::string>());
    f.set_attribute("/", "scale_mode", config.resolved["pipeline"]["scale"].get<std::string>());
    f.set_attribute("/", "noise", config.resolved["noise"].dump());
    f.set_attribute("/", "seed", static_cast<std::int64_t>(config.seed));
    f.set_attribute("/", "default_split", config.split_mode == "subject" ? std::string("subject") : std::string("random_frames"));
    f.set_attribute("/", "config", config.resolved.dump());
    f.set_attribute("/", "mae_occlusions", sum.mae_occlusions);
    f.set_attribute("/", "mae_displacements", sum.mae_displacements);
    f.set_attribute("/", "mae_both", sum.mae_both);
    f.set_attribute("/", "trials_skipped", static_cast<std::int64_t>(sum.skipped));
    f.close();  // checked: a failed flush must not be renamed into place
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  commit_temporary_file(tmp, out_path);
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

}  // namespace posemend
