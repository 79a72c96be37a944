// libposemend, the C ABI (infer/posemend.h; issue 6): the shared library against the C++ it wraps
// (StreamDenoiser, Denoiser::run_features, Denoiser::denoise), the Unity convention, errors for
// null and bad arguments, streams in threads, the exported symbols, an installed package used by
// a C99 consumer (tests/capi/consumer), and the C# binding under Mono (tests/capi/csharp).
// This test links the shared library (infer/capi/CMakeLists.txt adds it); the C++ reference
// comes from the static libraries, whose symbols the shared library does not export.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <thread>

#include "infer/artifact.h"
#include "infer/denoiser.h"
#include "infer/model_file.h"
#include "infer/posemend.h"
#include "mocap/msr.h"
#include "mocap/pipeline.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"
#include "core/text.h"
#include "support/c_consumer.h"
#include "support/test_models.h"
#include "support/sanitizers.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

#ifndef POSEMEND_CAPI_LIBRARY
#error "infer/capi/CMakeLists.txt defines POSEMEND_CAPI_LIBRARY for test_capi"
#endif
#ifndef POSEMEND_SANITIZER_PRELOAD
#error "tests/CMakeLists.txt defines POSEMEND_SANITIZER_PRELOAD for test_capi"
#endif

namespace posemend::test_capi {
namespace {

using test::run_command;
using test::temp_dir;

std::size_t u(int i) { return static_cast<std::size_t>(i); }
using test::shell_quote;

// The environment prefix for a program not built with the sanitizers (the C consumer, mono) that
// loads this build's libposemend; empty unless POSEMEND_SANITIZE. The library then needs the ASan
// runtime, which must be the first library loaded ("ASan runtime does not come first in initial
// library list"), so it is preloaded with UBSan's (tests/CMakeLists.txt finds both with
// -print-file-name). LeakSanitizer stays on; `lsan_suppressions` (a file, or "") names leaks of
// the host program itself to ignore.
std::string sanitizer_env(const std::string& lsan_suppressions = "") {
  const std::string preload = POSEMEND_SANITIZER_PRELOAD;
  if (preload.empty()) return "";
  std::string env = "LD_PRELOAD=" + shell_quote(preload) + " ASAN_OPTIONS=detect_leaks=1 ";
  if (!lsan_suppressions.empty()) env += "LSAN_OPTIONS=" + shell_quote("suppressions=" + lsan_suppressions + ":print_suppressions=0") + " ";
  return env;
}

// A rigid Kinect17 figure walking forward and turning (as in tests/test_denoise.cpp).
PoseSequence synthetic_sequence(int frames, double phase = 0, double fps = 30) {
  PoseSequence s = test::walking_figure(frames, fps, phase);
  // Some occlusions, so the occlusion encoding is exercised too.
  for (int f = 5; f < frames; f += 7) s.confidence[PoseSequence::at(f, kLeftWrist)] = 0.0f;
  return s;
}

// A random (He-initialised, untrained) network, z-scores fitted on `fit` with noise, as the
// deployment artifact the C ABI opens (fp32: the same weights as the HDF5 file would hold).
void write_random_model(const std::string& path, const PoseSequence& fit) {
  write_artifact(path, test::fitted_resnet_file(fit, 64, 7, 3), ArtifactPrecision::kFp32);
}

// A frame of a sequence as C joints, float-rounded, in a convention.
std::array<posemend_joint, kJointCount> c_frame(const PoseSequence& s, int f, Convention c = Convention::kNative) {
  std::array<posemend_joint, kJointCount> out{};
  for (int j = 0; j < kJointCount; ++j) {
    Vec3 p = s.position_m[PoseSequence::at(f, j)];
    Quat r = s.rotation[PoseSequence::at(f, j)];
    if (c == Convention::kUnity) {
      p = mirror_x(p);
      r = mirror_x(r);
    }
    posemend_joint& o = out[u(j)];
    for (int k = 0; k < 3; ++k) o.position[k] = static_cast<float>(p[k]);
    o.rotation[0] = static_cast<float>(r.x());
    o.rotation[1] = static_cast<float>(r.y());
    o.rotation[2] = static_cast<float>(r.z());
    o.rotation[3] = static_cast<float>(r.w());
    o.confidence = s.confidence[PoseSequence::at(f, j)];
  }
  return out;
}

// The sequence as the C side sees it (float-rounded), back in native doubles: the reference's input.
PoseSequence float_rounded(const PoseSequence& s) {
  PoseSequence r = s;
  for (int f = 0; f < s.frames; ++f) {
    const auto c = c_frame(s, f);
    for (int j = 0; j < kJointCount; ++j) {
      const posemend_joint& p = c[u(j)];
      r.position_m[PoseSequence::at(f, j)] = test::vec3_of(p.position);
      r.rotation[PoseSequence::at(f, j)] = test::quat_of_xyzw(p.rotation);
    }
  }
  return r;
}

// StreamDenoiser over a (float-rounded) sequence: frames x 17 positions and rotations.
struct Frames {
  std::vector<Vec3> position_m;
  std::vector<Quat> rotation;
};
Frames reference_stream(const Denoiser& d, const FilterSettings& filter, const PoseSequence& s, double fps = 0,
                        const JointPolicy& policy = {}) {
  StreamDenoiser stream(d, filter, fps, policy);
  Frames out;
  out.position_m.resize(u(s.frames * kJointCount));
  out.rotation.resize(u(s.frames * kJointCount));
  for (int f = 0; f < s.frames; ++f)
    stream.push(&s.position_m[PoseSequence::at(f, 0)], &s.rotation[PoseSequence::at(f, 0)], &s.confidence[PoseSequence::at(f, 0)],
                &out.position_m[PoseSequence::at(f, 0)], &out.rotation[PoseSequence::at(f, 0)]);
  return out;
}

// Largest difference between C output joints and the reference rounded to float (positions in
// metres, quaternion components), after mirroring the reference into `c`. It is 0 by
// construction when the C side works: libposemend.so is linked from the same objects as the
// reference (the same StreamDenoiser and Denoiser code, so the same doubles from the same
// float-rounded input), its only step of its own is rounding to float, and the mirror only
// negates. So the tests below expect exactly 0, not a tolerance.
double max_difference(const std::vector<posemend_joint>& got, const Frames& want, Convention c = Convention::kNative) {
  double worst = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    Vec3 p = want.position_m[i];
    Quat r = want.rotation[i];
    if (c == Convention::kUnity) {
      p = mirror_x(p);
      r = mirror_x(r);
    }
    for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(double(got[i].position[k]) - double(static_cast<float>(p[k]))));
    const std::array<double, 4> rq = {r.x(), r.y(), r.z(), r.w()};
    for (std::size_t k = 0; k < 4; ++k) worst = std::max(worst, std::abs(double(got[i].rotation[k]) - double(static_cast<float>(rq[k]))));
    if (got[i].confidence != 1.0f) return std::numeric_limits<double>::infinity();
  }
  return worst;
}

// Streams a sequence through a C stream: frames x 17 joints out.
std::vector<posemend_joint> c_stream(posemend_stream* stream, const PoseSequence& s, Convention c = Convention::kNative) {
  std::vector<posemend_joint> out(u(s.frames * kJointCount));
  for (int f = 0; f < s.frames; ++f) {
    const auto in = c_frame(s, f, c);
    EXPECT_EQ(posemend_stream_push(stream, in.data(), &out[PoseSequence::at(f, 0)]), POSEMEND_OK) << posemend_last_error();
  }
  return out;
}

posemend_options options_with(int filter, int convention = POSEMEND_CONVENTION_NATIVE) {
  posemend_options o;
  EXPECT_EQ(posemend_options_default(&o), POSEMEND_OK);
  o.filter = filter;
  o.convention = convention;
  return o;
}

FilterSettings filter_of(const posemend_options& o) {
  FilterSettings f;
  f.kind = o.filter == POSEMEND_FILTER_NONE        ? FilterSettings::Kind::kNone
           : o.filter == POSEMEND_FILTER_SG_CAUSAL ? FilterSettings::Kind::kSgCausal
           : o.filter == POSEMEND_FILTER_ONE_EURO  ? FilterSettings::Kind::kOneEuro
                                                   : FilterSettings::Kind::kSg;
  f.sg_window = o.sg_window;
  f.sg_order = o.sg_order;
  f.one_euro = {o.one_euro_min_cutoff_hz, o.one_euro_beta, o.one_euro_d_cutoff_hz};
  return f;
}

class CApi : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir("capi");
    seq_ = synthetic_sequence(90);
    model_path_ = dir_ + "/random.pmd";
    write_random_model(model_path_, seq_);
    ASSERT_EQ(posemend_model_open(model_path_.c_str(), &model_), POSEMEND_OK) << posemend_last_error();
    reference_ = std::make_unique<Denoiser>(Denoiser::load(model_path_));
  }
  void TearDown() override {
    posemend_model_close(model_);
    std::filesystem::remove_all(dir_);
  }
  std::string dir_, model_path_;
  PoseSequence seq_;
  posemend_model* model_ = nullptr;
  std::unique_ptr<Denoiser> reference_;
};

TEST(CApiQueries, VersionsCountsAndNames) {
  EXPECT_EQ(posemend_abi_version(), POSEMEND_ABI_VERSION);
  EXPECT_EQ(posemend_feature_layout_version(), kFeatureLayoutVersion);
  EXPECT_EQ(posemend_feature_count(), kFeatureCount);
  EXPECT_EQ(posemend_joint_count(), kJointCount);
  EXPECT_STRNE(posemend_version(), "");
  for (int j = 0; j < kJointCount; ++j) EXPECT_EQ(std::string(posemend_joint_name(j)), kJointNames[u(j)]);
  EXPECT_EQ(posemend_joint_name(-1), nullptr);
  EXPECT_EQ(posemend_joint_name(17), nullptr);
  EXPECT_STREQ(posemend_status_name(POSEMEND_ERROR_FILE), "POSEMEND_ERROR_FILE");
  posemend_options o;
  ASSERT_EQ(posemend_options_default(&o), POSEMEND_OK);
  EXPECT_EQ(o.struct_size, sizeof(posemend_options));
  EXPECT_EQ(o.filter, POSEMEND_FILTER_MODEL) << "ABI 8: the model's own filter (sg-causal for a model without one)";
  EXPECT_EQ(o.sg_window, 7);
  EXPECT_EQ(o.sg_order, 2);
  EXPECT_EQ(sizeof(posemend_options), 64u);  // the C# binding's layout
}

TEST(CApiModel, BadPathGivesAFileStatusAndNamesTheFile) {
  posemend_model* m = nullptr;
  EXPECT_EQ(posemend_model_open("/nonexistent/dir/model.pmd", &m), POSEMEND_ERROR_FILE);
  EXPECT_EQ(m, nullptr);
  EXPECT_NE(std::string(posemend_last_error()).find("/nonexistent/dir/model.pmd"), std::string::npos) << posemend_last_error();
  // A file that is not a model.
  const std::string dir = temp_dir("capi-bad");
  const std::string bogus = dir + "/not_a_model.pmd";
  std::ofstream(bogus) << "hello";
  EXPECT_EQ(posemend_model_open(bogus.c_str(), &m), POSEMEND_ERROR_FILE);
  EXPECT_EQ(std::string(posemend_last_error()),
            "posemend_model_open: " + bogus + ": error: byte 0: not a posemend model artifact: the file starts with [68 65 6C 6C 6F], "
            "expected the magic bytes 89 50 4D 44 0D 0A 1A 0A");
  std::filesystem::remove_all(dir);
}

// libposemend reads no HDF5: a model file from train is refused with the command that converts
// it, and that command's output opens.
TEST(CApiModel, AnHdf5ModelIsRefusedWithTheExportCommand) {
  POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS();
  const std::string dir = temp_dir("capi-h5");
  const std::string h5 = dir + "/trained.h5";
  save_model(h5, test::fitted_resnet_file(synthetic_sequence(30), 8, 1, 2));
  posemend_model* m = nullptr;
  EXPECT_EQ(posemend_model_open(h5.c_str(), &m), POSEMEND_ERROR_FILE);
  EXPECT_EQ(m, nullptr);
  EXPECT_EQ(std::string(posemend_last_error()), "posemend_model_open: " + h5 +
                                                    ": error: byte 0: an HDF5 model file, not a deployment artifact; the runtime "
                                                    "(libposemend) reads no HDF5: export it first: posemend export " +
                                                    h5 + " --out " + dir + "/trained.pmd");
  std::string out;
  ASSERT_EQ(run_command(shell_quote(test::posemend_binary()) + " export " + shell_quote(h5) + " --out " + shell_quote(dir + "/trained.pmd"), &out), 0) << out;
  ASSERT_EQ(posemend_model_open((dir + "/trained.pmd").c_str(), &m), POSEMEND_OK) << posemend_last_error();
  posemend_model_close(m);
  std::filesystem::remove_all(dir);
}

// ------------------------------------------------------------------------------------------
// The live formulation (ABI 4): a residual windowed model through the C ABI against the C++
// classes it wraps, as configs/sensor.json trains it (residual, window K) but small.

// A residual model with a window of 4 (z-scores fitted, untrained), and the frames it is run
// on: the walking figure with a wrist occluded for 12 frames, an elbow every third frame, and
// one frame (30) in which the body is lost (no joint tracked), so the hold, the ring and its
// restart (and the bone lengths' with it) are all exercised, with the bones projected.
Formulation live_formulation(int window = 4) {
  Formulation f;
  f.kind = Formulation::Kind::kResidual;
  f.bound = 0.2;
  f.occluded_bound = 0.5;
  f.window = window;
  f.hold = Formulation::Hold::kBone;  // configs/sensor.json's
  f.project_bones = true;             // and so
  f.filter.kind = FilterSettings::Kind::kOneEuro;  // and its own filter, as configs/sensor.json's
  f.filter.one_euro = {4.0, 64.0, 1.0};
  return f;
}
PoseSequence live_sequence(int frames = 60) {
  PoseSequence s = synthetic_sequence(frames, 0.4);
  for (int f = 8; f < 20; ++f) s.confidence[PoseSequence::at(f, kRightWrist)] = 0.0f;
  for (int f = 2; f < frames; f += 3) s.confidence[PoseSequence::at(f, kLeftElbow)] = 0.0f;
  for (int j = 0; j < kJointCount; ++j) s.confidence[PoseSequence::at(30, j)] = 0.0f;
  return s;
}

// Every weight of `m` rounded through fp16 as the fp16 artifact stores it (z-scores stay fp32):
// the network an fp16 .pmd opens as.
ModelFile fp16_rounded(ModelFile m) {
  for (Eigen::Index i = 0; i < m.model.params.size(); ++i) m.model.params[i] = fp16_to_float(float_to_fp16(m.model.params[i]));
  return m;
}

// The tolerance of a C call against the C++ class on the same frames (positions in metres,
// quaternion components). The C side opens the artifact (fp32: the same bits as the in-memory
// model; fp16: the same rounded bits as fp16_rounded), rounds the input to float exactly as the
// reference input was, and runs the same StreamDenoiser / Denoiser code at the same batch, so what
// may differ is the rounding of the outputs to float (half an ulp: 1.2e-7 at 2 m) and, where a
// compiler contracts or vectorises the two call sites differently, the order of the network's
// float sums (relative 1e-7 per product over at most 512 inputs, on features of about 1,
// times the body scale of about 1 m: a few 1e-6 at worst). 1e-5 covers both with room.
constexpr double kLiveTolerance = 1e-5;

class CApiLive : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = temp_dir("capi-live");
    seq_ = live_sequence();
    file_ = test::fitted_formulation_file(synthetic_sequence(90), live_formulation(), 48, 11, 5);
    write_artifact(dir_ + "/live.pmd", file_, ArtifactPrecision::kFp32);
    write_artifact(dir_ + "/live16.pmd", file_, ArtifactPrecision::kFp16);
    ASSERT_EQ(posemend_model_open((dir_ + "/live.pmd").c_str(), &model_), POSEMEND_OK) << posemend_last_error();
    ASSERT_EQ(posemend_model_open((dir_ + "/live16.pmd").c_str(), &model16_), POSEMEND_OK) << posemend_last_error();
    reference_ = std::make_unique<Denoiser>(file_);
    reference16_ = std::make_unique<Denoiser>(fp16_rounded(file_));
  }
  void TearDown() override {
    posemend_model_close(model_);
    posemend_model_close(model16_);
    std::filesystem::remove_all(dir_);
  }
  std::vector<posemend_joint> streamed(posemend_model* m, const posemend_options& o, const PoseSequence& s) {
    posemend_stream* st = nullptr;
    EXPECT_EQ(posemend_stream_create(m, &o, &st), POSEMEND_OK) << posemend_last_error();
    auto out = c_stream(st, s, o.convention == POSEMEND_CONVENTION_UNITY ? Convention::kUnity : Convention::kNative);
    posemend_stream_destroy(st);
    return out;
  }
  std::string dir_;
  PoseSequence seq_;
  ModelFile file_;
  posemend_model *model_ = nullptr, *model16_ = nullptr;
  std::unique_ptr<Denoiser> reference_, reference16_;
};

TEST_F(CApiLive, OpensAndReportsItsFormulation) {
  int32_t inputs = 0, outputs = 0, window = 0, lookahead = -1, residual = 0;
  ASSERT_EQ(posemend_model_input_count(model_, &inputs), POSEMEND_OK);
  ASSERT_EQ(posemend_model_output_count(model_, &outputs), POSEMEND_OK);
  ASSERT_EQ(posemend_model_window(model_, &window), POSEMEND_OK);
  ASSERT_EQ(posemend_model_lookahead(model_, &lookahead), POSEMEND_OK);
  ASSERT_EQ(posemend_model_is_residual(model_, &residual), POSEMEND_OK);
  int32_t hold = -1;
  ASSERT_EQ(posemend_model_hold(model_, &hold), POSEMEND_OK);
  EXPECT_EQ(hold, 1) << "bone";
  EXPECT_EQ(posemend_model_hold(model_, nullptr), POSEMEND_ERROR_NULL_ARGUMENT);
  int32_t projects = -1;
  ASSERT_EQ(posemend_model_projects_bones(model_, &projects), POSEMEND_OK);
  EXPECT_EQ(projects, 1);
  EXPECT_EQ(posemend_model_projects_bones(model_, nullptr), POSEMEND_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(inputs, 4 * (112 + 16));
  EXPECT_EQ(outputs, 112);
  EXPECT_EQ(window, 4);
  EXPECT_EQ(lookahead, 0);
  EXPECT_EQ(residual, 1);
  EXPECT_EQ(posemend_model_window(nullptr, &window), POSEMEND_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(posemend_model_input_count(model_, nullptr), POSEMEND_ERROR_NULL_ARGUMENT);
}

// The stream: the hold, the ring of K frames and its restart after the lost body, for every
// filter, in both conventions, and after a reset, against StreamDenoiser on the same frames.
TEST_F(CApiLive, StreamEqualsStreamDenoiser) {
  const PoseSequence rounded = float_rounded(seq_);
  double worst = 0;
  for (int filter : {POSEMEND_FILTER_NONE, POSEMEND_FILTER_SG_CAUSAL, POSEMEND_FILTER_ONE_EURO})
    for (int convention : {POSEMEND_CONVENTION_NATIVE, POSEMEND_CONVENTION_UNITY}) {
      const posemend_options o = options_with(filter, convention);
      const Convention c = convention == POSEMEND_CONVENTION_UNITY ? Convention::kUnity : Convention::kNative;
      const double d = max_difference(streamed(model_, o, seq_), reference_stream(*reference_, filter_of(o), rounded), c);
      EXPECT_LE(d, kLiveTolerance) << "filter " << filter << " convention " << convention;
      worst = std::max(worst, d);
    }
  std::printf("live stream through the C ABI against StreamDenoiser: %.3g at most (6 filter/convention runs)\n", worst);
  // A reset starts the ring afresh: the second run equals a fresh stream.
  const posemend_options o = options_with(POSEMEND_FILTER_SG_CAUSAL);
  posemend_stream* st = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, &o, &st), POSEMEND_OK);
  (void)c_stream(st, seq_);
  ASSERT_EQ(posemend_stream_reset(st), POSEMEND_OK);
  EXPECT_LE(max_difference(c_stream(st, seq_), reference_stream(*reference_, filter_of(o), rounded)), kLiveTolerance);
  posemend_stream_destroy(st);
}

// The model's own filter (ABI 8): posemend_model_filter reports it, the default options
// (POSEMEND_FILTER_MODEL) run it in streams and batch calls, exactly as the explicit One Euro
// options with its parameters do, and a model without one runs sg-causal for it.
TEST_F(CApiLive, TheDefaultFilterIsTheModelsOwn) {
  posemend_options o;
  ASSERT_EQ(posemend_options_default(&o), POSEMEND_OK);
  posemend_options own = o;
  ASSERT_EQ(posemend_model_filter(model_, &own), POSEMEND_OK) << posemend_last_error();
  EXPECT_EQ(own.filter, POSEMEND_FILTER_ONE_EURO);
  EXPECT_EQ(own.one_euro_min_cutoff_hz, 4.0);
  EXPECT_EQ(own.one_euro_beta, 64.0);
  EXPECT_EQ(own.one_euro_d_cutoff_hz, 1.0);
  EXPECT_EQ(own.sg_window, o.sg_window) << "the other fields untouched";
  const PoseSequence rounded = float_rounded(seq_);
  auto c_difference = [](const std::vector<posemend_joint>& x, const std::vector<posemend_joint>& y) {
    double worst = 0;
    for (std::size_t i = 0; i < x.size(); ++i)
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(double(x[i].position[k]) - double(y[i].position[k])));
    return worst;
  };
  const auto by_default = streamed(model_, o, seq_);
  EXPECT_EQ(c_difference(by_default, streamed(model_, own, seq_)), 0.0) << "the same filter, the same code";
  EXPECT_LE(max_difference(by_default, reference_stream(*reference_, file_.formulation.filter, rounded)), kLiveTolerance);
  EXPECT_GT(c_difference(by_default, streamed(model_, options_with(POSEMEND_FILTER_NONE), seq_)), 1e-4) << "the filter smooths";
  // Batch: posemend_model_denoise_frames with the defaults equals it with the explicit options.
  std::vector<posemend_joint> in(u(seq_.frames * kJointCount)), a(in.size()), b(in.size());
  for (int f = 0; f < seq_.frames; ++f) {
    const auto c = c_frame(seq_, f);
    std::copy(c.begin(), c.end(), in.begin() + f * kJointCount);
  }
  ASSERT_EQ(posemend_model_denoise_frames(model_, in.data(), a.data(), u(seq_.frames), &o), POSEMEND_OK) << posemend_last_error();
  ASSERT_EQ(posemend_model_denoise_frames(model_, in.data(), b.data(), u(seq_.frames), &own), POSEMEND_OK) << posemend_last_error();
  EXPECT_EQ(c_difference(a, b), 0.0);
  // Errors.
  EXPECT_EQ(posemend_model_filter(nullptr, &own), POSEMEND_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(posemend_model_filter(model_, nullptr), POSEMEND_ERROR_NULL_ARGUMENT);
  posemend_options bad = o;
  bad.struct_size = 8;
  EXPECT_EQ(posemend_model_filter(model_, &bad), POSEMEND_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(posemend_last_error()).find("struct_size is 8"), std::string::npos) << posemend_last_error();
  // A model without a filter of its own: the default is sg-causal.
  Formulation plain_live = live_formulation();
  plain_live.filter = FilterSettings{};
  write_artifact(dir_ + "/nofilter.pmd", test::fitted_formulation_file(synthetic_sequence(90), plain_live, 48, 11, 5), ArtifactPrecision::kFp32);
  posemend_model* m = nullptr;
  ASSERT_EQ(posemend_model_open((dir_ + "/nofilter.pmd").c_str(), &m), POSEMEND_OK) << posemend_last_error();
  posemend_options none_own = o;
  ASSERT_EQ(posemend_model_filter(m, &none_own), POSEMEND_OK);
  EXPECT_EQ(none_own.filter, POSEMEND_FILTER_SG_CAUSAL);
  EXPECT_EQ(c_difference(streamed(m, o, seq_), streamed(m, options_with(POSEMEND_FILTER_SG_CAUSAL), seq_)), 0.0);
  posemend_model_close(m);
}

// The fp16 artifact: the same as the stream over the fp16-rounded weights (kLiveTolerance), and
// within a stated bound of the fp32 model. The bound: each weight moves by at most 2^-11 of
// itself (4.9e-4), so the network's raw output moves by about that fraction of its size per
// layer (3 Dense layers: ~1.5e-3 relative, first order); the head's tanh has slope at most 1, so
// a feature moves by at most that fraction of the raw output (|raw| <~ 3 here, z-score std 0.05
// on outputs of about 60 sigma at most), i.e. < 5e-3 feature units, and decoded at the body's
// scale (< 1 m per unit) < 5e-3 m; the SG filter's weights sum to 1, so it does not amplify it.
TEST_F(CApiLive, Fp16ArtifactMatchesItsRoundedWeightsAndStaysNearFp32) {
  const PoseSequence rounded = float_rounded(seq_);
  const posemend_options o = options_with(POSEMEND_FILTER_SG_CAUSAL);
  const auto got16 = streamed(model16_, o, seq_);
  EXPECT_LE(max_difference(got16, reference_stream(*reference16_, filter_of(o), rounded)), kLiveTolerance);
  const double vs32 = max_difference(got16, reference_stream(*reference_, filter_of(o), rounded));
  std::printf("fp16 artifact against the fp32 model, live stream: %.3g m / quaternion component at most\n", vs32);
  EXPECT_LT(vs32, 5e-3);
  EXPECT_GT(vs32, 0.0) << "the fp16 weights were rounded";
}

// A temporal convolution network (model kind tcn) through the C ABI: its fp16 artifact streams
// like StreamDenoiser on the fp16-rounded model, and offline like Denoiser::denoise.
TEST(CApiTcn, Fp16ArtifactStreamsAndDenoisesLikeTheNativeDenoiser) {
  const std::string dir = temp_dir("capi-tcn");
  const ModelFile file = test::fitted_formulation_file(synthetic_sequence(90), live_formulation(), 24, 11, 5, 0.05f,
                                                       "first-frame", nn::ModelKind::tcn);
  write_artifact(dir + "/tcn.pmd", file, ArtifactPrecision::kFp16);
  posemend_model* model = nullptr;
  ASSERT_EQ(posemend_model_open((dir + "/tcn.pmd").c_str(), &model), POSEMEND_OK) << posemend_last_error();
  const Denoiser reference(fp16_rounded(file));
  const PoseSequence seq = live_sequence();
  const PoseSequence rounded = float_rounded(seq);
  const posemend_options o = options_with(POSEMEND_FILTER_SG_CAUSAL);
  posemend_stream* st = nullptr;
  ASSERT_EQ(posemend_stream_create(model, &o, &st), POSEMEND_OK) << posemend_last_error();
  EXPECT_LE(max_difference(c_stream(st, seq), reference_stream(reference, filter_of(o), rounded)), kLiveTolerance);
  posemend_stream_destroy(st);
  std::vector<posemend_joint> in(u(seq.frames * kJointCount)), got(in.size());
  for (int f = 0; f < seq.frames; ++f) {
    const auto c = c_frame(seq, f);
    std::copy(c.begin(), c.end(), in.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(f, 0)));
  }
  ASSERT_EQ(posemend_model_denoise_frames(model, in.data(), got.data(), u(seq.frames), &o), POSEMEND_OK) << posemend_last_error();
  PoseSequence native_in = rounded;
  native_in.fps = reference.fps();
  const PoseSequence want = reference.denoise(native_in, filter_of(o));
  EXPECT_LE(max_difference(got, Frames{want.position_m, want.rotation}), kLiveTolerance);
  posemend_model_close(model);
  std::filesystem::remove_all(dir);
}

// posemend_model_open_precision (ABI 6): int8 weights give what the C++ Denoiser with int8
// weights everywhere gives, streamed and offline (kLiveTolerance: the same code on the same
// quantised weights); they move the output by more than rounding and by less than 2 cm, 4 times
// fp16's 5e-3 m bound above (int8 rounds each weight by up to 2^-8 of its row's largest weight,
// fp16 by 2^-11 of itself; measured here: the figure printed). FP32 is posemend_model_open; an
// unknown precision opens nothing.
TEST_F(CApiLive, OpenPrecisionInt8MatchesTheInt8DenoiserAndStaysNearFp32) {
  posemend_model *m8 = nullptr, *m32 = nullptr;
  ASSERT_EQ(posemend_model_open_precision((dir_ + "/live.pmd").c_str(), POSEMEND_PRECISION_INT8, &m8), POSEMEND_OK) << posemend_last_error();
  ASSERT_EQ(posemend_model_open_precision((dir_ + "/live.pmd").c_str(), POSEMEND_PRECISION_FP32, &m32), POSEMEND_OK) << posemend_last_error();
  const Denoiser reference8(file_, WeightPrecision::kInt8, WeightUse::kEverywhere);
  const PoseSequence rounded = float_rounded(seq_);
  const posemend_options o = options_with(POSEMEND_FILTER_SG_CAUSAL);
  const auto got8 = streamed(m8, o, seq_);
  EXPECT_LE(max_difference(got8, reference_stream(reference8, filter_of(o), rounded)), kLiveTolerance);
  const double vs32 = max_difference(got8, reference_stream(*reference_, filter_of(o), rounded));
  std::printf("int8 weights against the fp32 model, live stream: %.3g m / quaternion component at most\n", vs32);
  EXPECT_LT(vs32, 2e-2);
  EXPECT_GT(vs32, 1e-5) << "the int8 weights were not used";
  const auto got32 = streamed(m32, o, seq_), plain = streamed(model_, o, seq_);
  ASSERT_EQ(got32.size(), plain.size());
  EXPECT_EQ(std::memcmp(got32.data(), plain.data(), got32.size() * sizeof(posemend_joint)), 0) << "FP32 is posemend_model_open";

  std::vector<posemend_joint> in(u(seq_.frames * kJointCount)), got(in.size());
  for (int f = 0; f < seq_.frames; ++f) {
    const auto c = c_frame(seq_, f);
    std::copy(c.begin(), c.end(), in.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(f, 0)));
  }
  const posemend_options sg = options_with(POSEMEND_FILTER_SG);
  ASSERT_EQ(posemend_model_denoise_frames(m8, in.data(), got.data(), u(seq_.frames), &sg), POSEMEND_OK) << posemend_last_error();
  PoseSequence native_in = rounded;
  native_in.fps = reference_->fps();
  const PoseSequence want = reference8.denoise(native_in, filter_of(sg));
  EXPECT_LE(max_difference(got, Frames{want.position_m, want.rotation}), kLiveTolerance) << "offline";
  posemend_model_close(m8);
  posemend_model_close(m32);

  for (const int32_t bad : {-1, 5}) {
    posemend_model* none = nullptr;
    EXPECT_EQ(posemend_model_open_precision((dir_ + "/live.pmd").c_str(), bad, &none), POSEMEND_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(none, nullptr);
    EXPECT_EQ(std::string(posemend_last_error()), "posemend_model_open_precision: precision " + std::to_string(bad) +
                                                      " is not a posemend_precision (0 fp32, 1 fp16, 2 bf16, 3 int8, 4 w8a8)");
  }
  EXPECT_EQ(posemend_model_open_precision(nullptr, POSEMEND_PRECISION_INT8, &m8), POSEMEND_ERROR_NULL_ARGUMENT);
  // W8A8 (ABI 9): the C ABI streams what the W8A8 Denoiser streams, and not what int8 does.
  posemend_model* mw = nullptr;
  ASSERT_EQ(posemend_model_open_precision((dir_ + "/live.pmd").c_str(), POSEMEND_PRECISION_W8A8, &mw), POSEMEND_OK) << posemend_last_error();
  const Denoiser reference_w(file_, WeightPrecision::kW8a8, WeightUse::kEverywhere);
  const posemend_options ow = options_with(POSEMEND_FILTER_SG_CAUSAL);
  const auto got_w = streamed(mw, ow, seq_);
  EXPECT_LE(max_difference(got_w, reference_stream(reference_w, filter_of(ow), rounded)), kLiveTolerance);
  EXPECT_GT(max_difference(got_w, reference_stream(reference8, filter_of(ow), rounded)), 1e-6) << "the activations were quantised too";
  posemend_model_close(mw);
}

// Offline: posemend_model_denoise_frames against Denoiser::denoise (the hold over the whole
// sequence, each frame's window padded at the sequence's start), every filter, fp32 and fp16.
TEST_F(CApiLive, BatchFramesEqualDenoiserDenoise) {
  const PoseSequence rounded = float_rounded(seq_);
  std::vector<posemend_joint> in(u(seq_.frames * kJointCount)), got(in.size());
  for (int f = 0; f < seq_.frames; ++f) {
    const auto c = c_frame(seq_, f);
    std::copy(c.begin(), c.end(), in.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(f, 0)));
  }
  for (int filter : {POSEMEND_FILTER_NONE, POSEMEND_FILTER_SG, POSEMEND_FILTER_SG_CAUSAL, POSEMEND_FILTER_ONE_EURO})
    for (const bool half : {false, true}) {
      const posemend_options o = options_with(filter);
      ASSERT_EQ(posemend_model_denoise_frames(half ? model16_ : model_, in.data(), got.data(), u(seq_.frames), &o), POSEMEND_OK)
          << posemend_last_error();
      PoseSequence native_in = rounded;
      native_in.fps = reference_->fps();
      const PoseSequence want = (half ? reference16_ : reference_)->denoise(native_in, filter_of(o));
      EXPECT_LE(max_difference(got, Frames{want.position_m, want.rotation}), kLiveTolerance) << "filter " << filter << " fp16 " << half;
    }
}

// Feature rows of the network's own width: the rows window_input builds from the held features
// give Denoiser::run_sequence's estimates (the head applied inside the call); in place too; a
// wrong width is an error naming both widths, and the ABI 3 call refuses rows it cannot size.
TEST_F(CApiLive, RunInputsTakesTheNetworksRowsAndChecksTheirWidth) {
  const Formulation& f = reference_->formulation();
  const EncodedSequence enc = encode_sequence(seq_, reference_->pipeline());
  std::vector<float> held(enc.features.size()), want(enc.features.size());
  nn::Workspace ws;
  reference_->run_sequence(enc.features, enc.occluded, want, ws);
  hold_occluded(enc.features.data(), enc.occluded.data(), enc.frames, held.data(), f);
  const auto width = u(f.inputs());
  std::vector<float> rows(u(enc.frames) * width), got(enc.features.size());
  for (int t = 0; t < enc.frames; ++t) window_input(f, held.data(), enc.occluded.data(), enc.frames, t, rows.data() + u(t) * width);
  ASSERT_EQ(posemend_model_run_inputs(model_, rows.data(), width, got.data(), kFeatureCount, u(enc.frames)), POSEMEND_OK)
      << posemend_last_error();
  // Features of about 1 in bone-scale units: float rounding of sums over 512 inputs, ~1e-6.
  double worst = 0;
  for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(double(got[i]) - double(want[i])));
  EXPECT_LE(worst, kLiveTolerance);
  // The head is inside: a row's output is its current block's features plus a correction of
  // at most the bound (tracked) or the occluded bound (occluded).
  for (int t = 0; t < enc.frames; ++t)
    for (int k = 0; k < kFeatureCount; ++k)
      EXPECT_LE(std::abs(got[u(t * kFeatureCount + k)] - rows[u(t) * width + (width - u(f.frame_inputs())) + u(k)]),
                f.occluded_bound + 1e-6);
  std::vector<float> inplace = rows;
  ASSERT_EQ(posemend_model_run_inputs(model_, inplace.data(), width, inplace.data(), kFeatureCount, u(enc.frames)), POSEMEND_OK);
  EXPECT_TRUE(std::equal(got.begin(), got.end(), inplace.begin()));
  EXPECT_EQ(posemend_model_run_inputs(model_, rows.data(), kFeatureCount, got.data(), kFeatureCount, 1), POSEMEND_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(posemend_last_error()).find("rows of 112 inputs and 112 outputs given; the model (residual (bounds 0.2, 0.5), "
                                                    "window 4, bones projected, One Euro 4/64/1 after) takes rows of 512 inputs and gives 112 outputs"),
            std::string::npos)
      << posemend_last_error();
  EXPECT_EQ(posemend_model_run_inputs(model_, rows.data(), width, got.data(), 224, 1), POSEMEND_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(posemend_model_run_features(model_, rows.data(), got.data(), 1), POSEMEND_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(posemend_last_error()).find("takes rows of 512 inputs, not 112 features: use posemend_model_run_inputs"),
            std::string::npos)
      << posemend_last_error();
  EXPECT_EQ(posemend_model_run_inputs(model_, nullptr, width, nullptr, kFeatureCount, 0), POSEMEND_OK);
  EXPECT_EQ(posemend_model_run_inputs(model_, nullptr, width, got.data(), kFeatureCount, 1), POSEMEND_ERROR_NULL_ARGUMENT);
}

// A model with look-ahead opens (denoise_frames runs it offline) but makes no stream.
TEST(CApiModel, ALookAheadModelRunsOfflineOnly) {
  const std::string dir = temp_dir("capi-lookahead");
  Formulation f = live_formulation(3);
  f.lookahead = 1;
  write_artifact(dir + "/ahead.pmd", test::fitted_formulation_file(synthetic_sequence(30), f, 8, 1, 2), ArtifactPrecision::kFp32);
  posemend_model* m = nullptr;
  ASSERT_EQ(posemend_model_open((dir + "/ahead.pmd").c_str(), &m), POSEMEND_OK) << posemend_last_error();
  const PoseSequence s = synthetic_sequence(20);
  std::vector<posemend_joint> in(u(20 * kJointCount)), out(in.size());
  for (int t = 0; t < 20; ++t) {
    const auto c = c_frame(s, t);
    std::copy(c.begin(), c.end(), in.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(t, 0)));
  }
  EXPECT_EQ(posemend_model_denoise_frames(m, in.data(), out.data(), 20, nullptr), POSEMEND_OK) << posemend_last_error();
  posemend_stream* st = nullptr;
  EXPECT_EQ(posemend_stream_create(m, nullptr, &st), POSEMEND_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(st, nullptr);
  EXPECT_NE(std::string(posemend_last_error()).find("runs offline only"), std::string::npos) << posemend_last_error();
  posemend_model_close(m);
  std::filesystem::remove_all(dir);
}

TEST_F(CApi, OpenCloseAndFps) {
  double fps = 0;
  ASSERT_EQ(posemend_model_fps(model_, &fps), POSEMEND_OK);
  EXPECT_EQ(fps, 30.0);
  EXPECT_STREQ(posemend_last_error(), "");
  posemend_model_close(nullptr);     // allowed
  posemend_stream_destroy(nullptr);  // allowed
}

TEST_F(CApi, StreamEqualsStreamDenoiserForEveryFilter) {
  const PoseSequence rounded = float_rounded(seq_);
  std::vector<std::vector<posemend_joint>> outputs;
  for (int filter : {POSEMEND_FILTER_NONE, POSEMEND_FILTER_SG_CAUSAL, POSEMEND_FILTER_ONE_EURO, POSEMEND_FILTER_SG}) {
    posemend_options o = options_with(filter);
    if (filter == POSEMEND_FILTER_ONE_EURO) o.one_euro_beta = 0.5;
    posemend_stream* s = nullptr;
    ASSERT_EQ(posemend_stream_create(model_, &o, &s), POSEMEND_OK) << posemend_last_error();
    const auto got = c_stream(s, seq_);
    outputs.push_back(got);
    const Frames want = reference_stream(*reference_, filter_of(o), rounded);
    EXPECT_EQ(max_difference(got, want), 0.0) << "filter " << filter;
    // reset: the same again.
    ASSERT_EQ(posemend_stream_reset(s), POSEMEND_OK);
    EXPECT_EQ(max_difference(c_stream(s, seq_), want), 0.0) << "filter " << filter << " after reset";
    posemend_stream_destroy(s);
  }
  // The comparison can tell filters apart: none, sg-causal and one-euro differ (sg in a stream
  // is sg-causal).
  auto differ = [](const std::vector<posemend_joint>& a, const std::vector<posemend_joint>& b) {
    double worst = 0;
    for (std::size_t i = 0; i < a.size(); ++i)
      for (int k = 0; k < 3; ++k) worst = std::max(worst, double(std::abs(a[i].position[k] - b[i].position[k])));
    return worst;
  };
  EXPECT_GT(differ(outputs[0], outputs[1]), 1e-3);
  EXPECT_GT(differ(outputs[0], outputs[2]), 1e-3);
  EXPECT_EQ(differ(outputs[1], outputs[3]), 0.0);
  // options.fps: One Euro at the stream's own rate (15 Hz here, the model's is 30).
  posemend_options o15 = options_with(POSEMEND_FILTER_ONE_EURO);
  o15.one_euro_beta = 0.5;
  o15.fps = 15;
  posemend_stream* s15 = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, &o15, &s15), POSEMEND_OK) << posemend_last_error();
  const auto got15 = c_stream(s15, seq_);
  posemend_stream_destroy(s15);
  EXPECT_EQ(max_difference(got15, reference_stream(*reference_, filter_of(o15), rounded, 15.0)), 0.0);
  EXPECT_GT(differ(got15, outputs[2]), 1e-4);
}

TEST_F(CApi, PushInPlaceEqualsSeparateBuffers) {
  const posemend_options o = options_with(POSEMEND_FILTER_ONE_EURO, POSEMEND_CONVENTION_UNITY);
  posemend_stream *a = nullptr, *b = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, &o, &a), POSEMEND_OK);
  ASSERT_EQ(posemend_stream_create(model_, &o, &b), POSEMEND_OK);
  for (int f = 0; f < seq_.frames; ++f) {
    auto frame = c_frame(seq_, f, Convention::kUnity);
    std::array<posemend_joint, kJointCount> out{};
    ASSERT_EQ(posemend_stream_push(a, frame.data(), out.data()), POSEMEND_OK);
    ASSERT_EQ(posemend_stream_push(b, frame.data(), frame.data()), POSEMEND_OK);
    ASSERT_EQ(std::memcmp(out.data(), frame.data(), sizeof out), 0) << "frame " << f;
  }
  posemend_stream_destroy(a);
  posemend_stream_destroy(b);
}

TEST_F(CApi, ModelsOpenConcurrently) {
  std::array<posemend_model*, 4> models{};
  std::array<posemend_status, 4> status{};
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < models.size(); ++i)
    threads.emplace_back([&, i] { status[i] = posemend_model_open(model_path_.c_str(), &models[i]); });
  for (auto& t : threads) t.join();
  for (std::size_t i = 0; i < models.size(); ++i) {
    EXPECT_EQ(status[i], POSEMEND_OK);
    posemend_model_close(models[i]);
  }
}

TEST_F(CApi, UnityConventionMirrorsPositionsAndRotations) {
  const posemend_options native = options_with(POSEMEND_FILTER_SG_CAUSAL);
  const posemend_options unity = options_with(POSEMEND_FILTER_SG_CAUSAL, POSEMEND_CONVENTION_UNITY);
  posemend_stream *sn = nullptr, *su = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, &native, &sn), POSEMEND_OK);
  ASSERT_EQ(posemend_stream_create(model_, &unity, &su), POSEMEND_OK);
  const auto got_native = c_stream(sn, seq_);
  const auto got_unity = c_stream(su, seq_, Convention::kUnity);  // mirrored input
  const Frames want = reference_stream(*reference_, filter_of(native), float_rounded(seq_));
  EXPECT_EQ(max_difference(got_native, want), 0.0);
  EXPECT_EQ(max_difference(got_unity, want, Convention::kUnity), 0.0);  // mirrored output
  // And the mirror is visible: x flips, the quaternion's y and z flip (exactly: both are the
  // same rounded reference, and negation commutes with rounding).
  const std::size_t i = PoseSequence::at(40, kLeftWrist);
  EXPECT_EQ(got_unity[i].position[0], -got_native[i].position[0]);
  EXPECT_EQ(got_unity[i].position[1], got_native[i].position[1]);
  EXPECT_EQ(got_unity[i].rotation[0], got_native[i].rotation[0]);
  EXPECT_EQ(got_unity[i].rotation[1], -got_native[i].rotation[1]);
  EXPECT_EQ(got_unity[i].rotation[2], -got_native[i].rotation[2]);
  EXPECT_GT(std::abs(got_native[i].position[0]), 0.05f);
  posemend_stream_destroy(sn);
  posemend_stream_destroy(su);
}

TEST_F(CApi, RotationsFromPositionsWhenAllRotationsAreZero) {
  PoseSequence positions_only = float_rounded(seq_);
  for (Quat& r : positions_only.rotation) r = Quat(0, 0, 0, 0);
  PoseSequence derived = positions_only;
  rotations_from_positions(derived);  // per frame
  const posemend_options o = options_with(POSEMEND_FILTER_NONE);
  posemend_stream* s = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, &o, &s), POSEMEND_OK);
  std::vector<posemend_joint> got(u(seq_.frames * kJointCount));
  for (int f = 0; f < seq_.frames; ++f) {
    auto in = c_frame(positions_only, f);
    for (auto& j : in) EXPECT_EQ(j.rotation[3], 0.0f);
    ASSERT_EQ(posemend_stream_push(s, in.data(), &got[PoseSequence::at(f, 0)]), POSEMEND_OK) << posemend_last_error();
  }
  EXPECT_EQ(max_difference(got, reference_stream(*reference_, filter_of(o), derived)), 0.0);
  posemend_stream_destroy(s);
}

TEST_F(CApi, BatchFeaturesEqualRunFeatures) {
  const EncodedSequence enc = encode_sequence(seq_, reference_->pipeline());
  const std::size_t rows = u(enc.frames);
  std::vector<float> want(enc.features.size()), got(enc.features.size());
  nn::Workspace ws;
  reference_->run_features(enc.features, want, ws);
  ASSERT_EQ(posemend_model_run_features(model_, enc.features.data(), got.data(), rows), POSEMEND_OK) << posemend_last_error();
  // The C call runs Denoiser::run_features itself (the same objects, the same batch): the same bits.
  EXPECT_EQ(got, want);
  // In place.
  std::vector<float> inplace = enc.features;
  ASSERT_EQ(posemend_model_run_features(model_, inplace.data(), inplace.data(), rows), POSEMEND_OK);
  EXPECT_EQ(inplace, got);
  // Zero rows is fine, even with null buffers.
  EXPECT_EQ(posemend_model_run_features(model_, nullptr, nullptr, 0), POSEMEND_OK);
}

TEST_F(CApi, BatchFramesEqualDenoiserDenoise) {
  const PoseSequence rounded = float_rounded(seq_);
  std::vector<posemend_joint> in(u(seq_.frames * kJointCount)), got(in.size());
  for (int f = 0; f < seq_.frames; ++f) {
    const auto c = c_frame(seq_, f, Convention::kUnity);
    std::copy(c.begin(), c.end(), in.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(f, 0)));
  }
  for (int filter : {POSEMEND_FILTER_NONE, POSEMEND_FILTER_SG, POSEMEND_FILTER_SG_CAUSAL, POSEMEND_FILTER_ONE_EURO}) {
    const posemend_options o = options_with(filter, POSEMEND_CONVENTION_UNITY);
    ASSERT_EQ(posemend_model_denoise_frames(model_, in.data(), got.data(), u(seq_.frames), &o), POSEMEND_OK) << posemend_last_error();
    PoseSequence native_in = rounded;
    native_in.fps = reference_->fps();
    const PoseSequence want = reference_->denoise(native_in, filter_of(o));
    EXPECT_EQ(max_difference(got, Frames{want.position_m, want.rotation}, Convention::kUnity), 0.0) << "filter " << filter;
  }
  EXPECT_EQ(posemend_model_denoise_frames(model_, in.data(), in.data(), u(seq_.frames), nullptr), POSEMEND_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(posemend_last_error()).find("overlap"), std::string::npos);
  EXPECT_EQ(posemend_model_denoise_frames(model_, nullptr, nullptr, 0, nullptr), POSEMEND_OK);
}

// options.apply: the joint policy, in a stream and in a batch, is StreamDenoiser's and
// Denoiser::denoise's (exactly, as above), and with it every tracked joint comes back as the
// sensor gave it (up to the feature round trip's rounding), the occluded ones as the network's.
TEST_F(CApi, ApplyOccludedKeepsTrackedJoints) {
  const PoseSequence rounded = float_rounded(seq_);
  posemend_options o = options_with(POSEMEND_FILTER_NONE);
  o.apply = POSEMEND_APPLY_OCCLUDED;
  JointPolicy occluded;
  occluded.kind = JointPolicy::Kind::kOccluded;
  posemend_stream* s = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, &o, &s), POSEMEND_OK) << posemend_last_error();
  const auto streamed = c_stream(s, seq_);
  posemend_stream_destroy(s);
  EXPECT_EQ(max_difference(streamed, reference_stream(*reference_, filter_of(o), rounded, 0, occluded)), 0.0);
  std::vector<posemend_joint> in(u(seq_.frames * kJointCount)), batch(in.size());
  for (int f = 0; f < seq_.frames; ++f) {
    const auto c = c_frame(seq_, f);
    std::copy(c.begin(), c.end(), in.begin() + static_cast<std::ptrdiff_t>(PoseSequence::at(f, 0)));
  }
  ASSERT_EQ(posemend_model_denoise_frames(model_, in.data(), batch.data(), u(seq_.frames), &o), POSEMEND_OK) << posemend_last_error();
  PoseSequence native_in = rounded;
  native_in.fps = reference_->fps();
  const PoseSequence want = reference_->denoise(native_in, filter_of(o), nullptr, occluded);
  EXPECT_EQ(max_difference(batch, Frames{want.position_m, want.rotation}), 0.0);
  const PoseSequence all = reference_->denoise(native_in, filter_of(o));
  const std::vector<posemend_joint>* outputs[] = {&streamed, &batch};
  for (const auto* got : outputs) {
    double tracked = 0, occluded_moved = 0;
    for (std::size_t i = 0; i < got->size(); ++i) {
      const Vec3 p = test::vec3_of((*got)[i].position);
      if (rounded.confidence[i] > 0) tracked = std::max(tracked, (p - rounded.position_m[i]).norm());
      else occluded_moved = std::max(occluded_moved, (p - rounded.position_m[i]).norm());
    }
    EXPECT_LT(tracked, 1e-5);        // float rounding of features and output
    EXPECT_GT(occluded_moved, 1e-3);  // the occluded wrist is the network's, not the input's
  }
  // Without the policy the random network moves the tracked joints too: the test can tell.
  double moved = 0;
  for (std::size_t i = 0; i < all.position_m.size(); ++i)
    if (rounded.confidence[i] > 0) moved = std::max(moved, (all.position_m[i] - rounded.position_m[i]).norm());
  EXPECT_GT(moved, 1e-3);
}

TEST_F(CApi, NullAndBadArgumentsAreErrors) {
  posemend_stream* s = nullptr;
  posemend_joint in[17] = {}, out[17] = {};
  float f[112] = {};
  double fps = 0;
  auto expect = [](posemend_status got, posemend_status want, const char* text) {
    EXPECT_EQ(got, want) << posemend_status_name(got);
    EXPECT_NE(std::string(posemend_last_error()).find(text), std::string::npos) << posemend_last_error();
  };
  posemend_model* m = nullptr;
  expect(posemend_model_open(nullptr, &m), POSEMEND_ERROR_NULL_ARGUMENT, "path is NULL");
  expect(posemend_model_open(model_path_.c_str(), nullptr), POSEMEND_ERROR_NULL_ARGUMENT, "out_model is NULL");
  expect(posemend_model_fps(nullptr, &fps), POSEMEND_ERROR_NULL_ARGUMENT, "model is NULL");
  expect(posemend_model_fps(model_, nullptr), POSEMEND_ERROR_NULL_ARGUMENT, "out_fps is NULL");
  expect(posemend_model_run_features(nullptr, f, f, 1), POSEMEND_ERROR_NULL_ARGUMENT, "model is NULL");
  expect(posemend_model_run_features(model_, nullptr, f, 1), POSEMEND_ERROR_NULL_ARGUMENT, "in is NULL");
  expect(posemend_model_run_features(model_, f, nullptr, 1), POSEMEND_ERROR_NULL_ARGUMENT, "out is NULL");
  expect(posemend_model_run_features(model_, f, f, std::numeric_limits<size_t>::max()), POSEMEND_ERROR_INVALID_ARGUMENT, "too large");
  expect(posemend_model_denoise_frames(model_, nullptr, out, 1, nullptr), POSEMEND_ERROR_NULL_ARGUMENT, "in is NULL");
  expect(posemend_options_default(nullptr), POSEMEND_ERROR_NULL_ARGUMENT, "options is NULL");
  expect(posemend_stream_create(nullptr, nullptr, &s), POSEMEND_ERROR_NULL_ARGUMENT, "model is NULL");
  expect(posemend_stream_create(model_, nullptr, nullptr), POSEMEND_ERROR_NULL_ARGUMENT, "out_stream is NULL");
  expect(posemend_stream_push(nullptr, in, out), POSEMEND_ERROR_NULL_ARGUMENT, "stream is NULL");
  expect(posemend_stream_reset(nullptr), POSEMEND_ERROR_NULL_ARGUMENT, "stream is NULL");

  posemend_options o = options_with(POSEMEND_FILTER_SG_CAUSAL);
  posemend_options bad = o;
  bad.struct_size = 12;
  expect(posemend_stream_create(model_, &bad, &s), POSEMEND_ERROR_INVALID_ARGUMENT, "struct_size is 12");
  bad = o;
  bad.filter = 9;
  expect(posemend_stream_create(model_, &bad, &s), POSEMEND_ERROR_INVALID_ARGUMENT, "filter is 9");
  bad = o;
  bad.convention = 2;
  expect(posemend_stream_create(model_, &bad, &s), POSEMEND_ERROR_INVALID_ARGUMENT, "convention is 2");
  bad = o;
  bad.sg_window = 4;
  expect(posemend_stream_create(model_, &bad, &s), POSEMEND_ERROR_INVALID_ARGUMENT, "options.sg_window/sg_order: Savitzky-Golay: window length must be odd and >= 3, got 4");
  bad = o;
  bad.sg_order = 7;
  expect(posemend_stream_create(model_, &bad, &s), POSEMEND_ERROR_INVALID_ARGUMENT, "options.sg_window/sg_order: Savitzky-Golay: polynomial order must be in [0, window - 1] = [0, 6], got 7");
  bad = o;
  bad.one_euro_min_cutoff_hz = 0;
  expect(posemend_stream_create(model_, &bad, &s), POSEMEND_ERROR_INVALID_ARGUMENT, "options.one_euro_*: One Euro: min_cutoff_hz must be finite and > 0");
  bad = o;
  bad.one_euro_beta = std::nan("");
  expect(posemend_model_denoise_frames(model_, in, out, 1, &bad), POSEMEND_ERROR_INVALID_ARGUMENT, "options.one_euro_*: One Euro: beta must be finite and >= 0");
  bad = o;
  bad.fps = -30;
  expect(posemend_stream_create(model_, &bad, &s), POSEMEND_ERROR_INVALID_ARGUMENT, "fps must be a finite number >= 0");
  bad = o;
  bad.apply = 3;
  expect(posemend_stream_create(model_, &bad, &s), POSEMEND_ERROR_INVALID_ARGUMENT, "apply is 3, expected 0 (all), 1 (occluded) or 2 (low-confidence)");
  bad = o;
  bad.apply = POSEMEND_APPLY_LOW_CONFIDENCE;
  bad.apply_threshold = 0;
  expect(posemend_model_denoise_frames(model_, in, out, 1, &bad), POSEMEND_ERROR_INVALID_ARGUMENT,
         "options.apply_threshold: joint policy: the confidence threshold must be in (0, 1]");
  EXPECT_EQ(s, nullptr);

  ASSERT_EQ(posemend_stream_create(model_, &o, &s), POSEMEND_OK);
  EXPECT_STREQ(posemend_last_error(), "");
  expect(posemend_stream_push(s, nullptr, out), POSEMEND_ERROR_NULL_ARGUMENT, "in is NULL");
  expect(posemend_stream_push(s, in, nullptr), POSEMEND_ERROR_NULL_ARGUMENT, "out is NULL");
  auto frame = c_frame(seq_, 0);
  frame[u(kHead)].position[1] = std::numeric_limits<float>::quiet_NaN();
  expect(posemend_stream_push(s, frame.data(), out), POSEMEND_ERROR_INVALID_ARGUMENT, "joint 4 (head): position is not finite");
  frame = c_frame(seq_, 0);
  frame[u(kRightAnkle)].rotation[0] = std::numeric_limits<float>::infinity();
  expect(posemend_stream_push(s, frame.data(), out), POSEMEND_ERROR_INVALID_ARGUMENT, "right_ankle): rotation is not finite");
  frame = c_frame(seq_, 0);
  frame[u(kTorso)].confidence = 1.5f;
  expect(posemend_stream_push(s, frame.data(), out), POSEMEND_ERROR_INVALID_ARGUMENT, "outside [0, 1]");
  // A rejected frame leaves the stream as it was: it still equals the reference.
  const auto got = c_stream(s, seq_);
  EXPECT_EQ(max_difference(got, reference_stream(*reference_, filter_of(o), float_rounded(seq_))), 0.0);
  posemend_stream_destroy(s);
}

TEST_F(CApi, LastErrorIsPerThread) {
  posemend_model* m = nullptr;
  ASSERT_EQ(posemend_model_open("/nonexistent/x.h5", &m), POSEMEND_ERROR_FILE);
  std::string other;
  std::thread([&] {
    other = posemend_last_error();
    double fps = 0;
    EXPECT_EQ(posemend_model_fps(nullptr, &fps), POSEMEND_ERROR_NULL_ARGUMENT);
  }).join();
  EXPECT_EQ(other, "");
  EXPECT_NE(std::string(posemend_last_error()).find("/nonexistent/x.h5"), std::string::npos);
}

TEST_F(CApi, TwoStreamsInTwoThreadsEqualSequential) {
  const PoseSequence a = seq_, b = synthetic_sequence(90, 1.3);
  const posemend_options o = options_with(POSEMEND_FILTER_ONE_EURO);
  auto run = [&](const PoseSequence& s) {
    posemend_stream* st = nullptr;
    EXPECT_EQ(posemend_stream_create(model_, &o, &st), POSEMEND_OK);
    auto r = c_stream(st, s);
    posemend_stream_destroy(st);
    return r;
  };
  const auto seq_a = run(a), seq_b = run(b);
  for (int round = 0; round < 3; ++round) {
    std::vector<posemend_joint> par_a, par_b;
    std::thread ta([&] { par_a = run(a); });
    std::thread tb([&] { par_b = run(b); });
    ta.join();
    tb.join();
    ASSERT_EQ(par_a.size(), seq_a.size());
    ASSERT_EQ(par_b.size(), seq_b.size());
    EXPECT_EQ(std::memcmp(par_a.data(), seq_a.data(), seq_a.size() * sizeof(posemend_joint)), 0);
    EXPECT_EQ(std::memcmp(par_b.data(), seq_b.data(), seq_b.size() * sizeof(posemend_joint)), 0);
  }
}

TEST_F(CApi, StreamOutlivesItsClosedModel) {
  const posemend_options o = options_with(POSEMEND_FILTER_SG_CAUSAL);
  posemend_stream* s = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, &o, &s), POSEMEND_OK);
  posemend_model_close(model_);
  model_ = nullptr;
  EXPECT_EQ(max_difference(c_stream(s, seq_), reference_stream(*reference_, filter_of(o), float_rounded(seq_))), 0.0);
  posemend_stream_destroy(s);
}

// ------------------------------------------------------------------------------------------
// More than one body per stream (ABI 5): posemend_stream_push_body on the live model. Every
// comparison is between two calls into the same libposemend (the same StreamDenoiser code on the
// same float frames), so the outputs are equal byte for byte.

// Pushes frame f of s as `body` (posemend_stream_push for body < 0), the output out.
std::array<posemend_joint, kJointCount> push_as(posemend_stream* st, long body, const PoseSequence& s, int f) {
  const auto in = c_frame(s, f);
  std::array<posemend_joint, kJointCount> out{};
  const posemend_status got = body < 0 ? posemend_stream_push(st, in.data(), out.data())
                                       : posemend_stream_push_body(st, static_cast<uint32_t>(body), in.data(), out.data());
  EXPECT_EQ(got, POSEMEND_OK) << posemend_last_error();
  return out;
}
bool same(const std::array<posemend_joint, kJointCount>& a, const std::array<posemend_joint, kJointCount>& b) {
  return std::memcmp(a.data(), b.data(), sizeof a) == 0;
}

TEST_F(CApiLive, InterleavedBodiesEachGiveWhatAStreamOfTheirOwnGives) {
  const posemend_options o = options_with(POSEMEND_FILTER_SG_CAUSAL);
  const PoseSequence other = synthetic_sequence(seq_.frames, 1.1);  // seq_ has a lost frame (30): body 5's only
  posemend_stream *mixed = nullptr, *alone_a = nullptr, *alone_b = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, &o, &mixed), POSEMEND_OK);
  ASSERT_EQ(posemend_stream_create(model_, &o, &alone_a), POSEMEND_OK);
  ASSERT_EQ(posemend_stream_create(model_, &o, &alone_b), POSEMEND_OK);
  int32_t count = -1;
  for (int f = 0; f < seq_.frames; ++f) {
    // Body 0 through the ABI 4 call, body 5 through the new one; alone: ABI 4 calls only.
    EXPECT_TRUE(same(push_as(mixed, -1, other, f), push_as(alone_b, -1, other, f))) << "body 0 frame " << f;
    EXPECT_TRUE(same(push_as(mixed, 5, seq_, f), push_as(alone_a, -1, seq_, f))) << "body 5 frame " << f;
    ASSERT_EQ(posemend_stream_body_count(mixed, &count), POSEMEND_OK);
    EXPECT_EQ(count, 2);
    if (f == 40) {  // body 5 leaves and comes back: afresh, like a reset stream; body 0 unaffected
      int32_t removed = -1;
      ASSERT_EQ(posemend_stream_remove_body(mixed, 5, &removed), POSEMEND_OK);
      EXPECT_EQ(removed, 1);
      ASSERT_EQ(posemend_stream_remove_body(mixed, 5, &removed), POSEMEND_OK);
      EXPECT_EQ(removed, 0);
      ASSERT_EQ(posemend_stream_remove_body(mixed, 99, nullptr), POSEMEND_OK);
      ASSERT_EQ(posemend_stream_reset(alone_a), POSEMEND_OK);
    }
  }
  // reset forgets every body.
  ASSERT_EQ(posemend_stream_reset(mixed), POSEMEND_OK);
  ASSERT_EQ(posemend_stream_body_count(mixed, &count), POSEMEND_OK);
  EXPECT_EQ(count, 0);
  posemend_stream_destroy(mixed);
  posemend_stream_destroy(alone_a);
  posemend_stream_destroy(alone_b);
}

TEST_F(CApiLive, TheBodyCapGivesALimitStatusAndTheTimeoutFreesASilentBody) {
  posemend_stream* st = nullptr;
  ASSERT_EQ(posemend_stream_create(model_, nullptr, &st), POSEMEND_OK);
  ASSERT_EQ(posemend_stream_set_body_limits(st, 2, 3), POSEMEND_OK);
  push_as(st, 10, seq_, 0);
  push_as(st, 11, seq_, 0);
  const auto in = c_frame(seq_, 1);
  std::array<posemend_joint, kJointCount> out{};
  out[0].confidence = 0.25f;  // a marker: a refused call writes nothing
  EXPECT_EQ(posemend_stream_push_body(st, 12, in.data(), out.data()), POSEMEND_ERROR_LIMIT);
  EXPECT_NE(std::string(posemend_last_error()).find("posemend_stream_push_body: body 12 refused: 2 bodies are live"), std::string::npos)
      << posemend_last_error();
  EXPECT_STREQ(posemend_status_name(POSEMEND_ERROR_LIMIT), "POSEMEND_ERROR_LIMIT");
  EXPECT_EQ(out[0].confidence, 0.25f);
  // Bad limits: refused, the limits kept.
  EXPECT_EQ(posemend_stream_set_body_limits(st, 1, 3), POSEMEND_ERROR_INVALID_ARGUMENT);  // 2 are live
  EXPECT_NE(std::string(posemend_last_error()).find("below the 2 bodies live"), std::string::npos) << posemend_last_error();
  EXPECT_EQ(posemend_stream_set_body_limits(st, 1025, 3), POSEMEND_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(posemend_stream_set_body_limits(st, 2, -1), POSEMEND_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(posemend_last_error()).find("expected >= 0"), std::string::npos) << posemend_last_error();
  // Body 10's frame was the stream's first (the refused one did not count): two more frames of
  // body 11 keep it among the last 3; at the next push it is not, and it is dropped first.
  for (int f = 1; f <= 2; ++f) push_as(st, 11, seq_, f);
  int32_t count = 0;
  ASSERT_EQ(posemend_stream_body_count(st, &count), POSEMEND_OK);
  EXPECT_EQ(count, 2);
  push_as(st, 11, seq_, 3);
  ASSERT_EQ(posemend_stream_body_count(st, &count), POSEMEND_OK);
  EXPECT_EQ(count, 1);
  EXPECT_EQ(posemend_stream_push_body(st, 12, in.data(), out.data()), POSEMEND_OK) << posemend_last_error();
  // Null arguments.
  EXPECT_EQ(posemend_stream_push_body(nullptr, 1, in.data(), out.data()), POSEMEND_ERROR_NULL_ARGUMENT);
  EXPECT_NE(std::string(posemend_last_error()).find("posemend_stream_push_body: stream is NULL"), std::string::npos);
  EXPECT_EQ(posemend_stream_push_body(st, 1, nullptr, out.data()), POSEMEND_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(posemend_stream_remove_body(nullptr, 1, nullptr), POSEMEND_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(posemend_stream_set_body_limits(nullptr, 2, 3), POSEMEND_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(posemend_stream_body_count(st, nullptr), POSEMEND_ERROR_NULL_ARGUMENT);
  EXPECT_EQ(posemend_stream_body_count(nullptr, &count), POSEMEND_ERROR_NULL_ARGUMENT);
  posemend_stream_destroy(st);
}

// ------------------------------------------------------------------------------------------
// The shared object: only the C API is exported, and nothing of train/ is in it.

TEST(CApiLibrary, ExportsOnlyTheCApiAndHoldsNothingOfTrain) {
  std::string out;
  if (run_command("command -v nm", &out) != 0) GTEST_SKIP() << "nm not found";
  ASSERT_EQ(run_command(std::string("nm -D --defined-only ") + shell_quote(POSEMEND_CAPI_LIBRARY), &out), 0) << out;
  std::istringstream lines(out);
  std::string line;
  int exported = 0;
  while (std::getline(lines, line)) {
    const std::string name = line.substr(line.rfind(' ') + 1);
    EXPECT_EQ(name.rfind("posemend_", 0), 0u) << "exported: " << line;
    ++exported;
  }
  EXPECT_EQ(exported, 32);  // ABI 4 added 6, ABI 5 the 4 body calls and posemend_model_hold, ABI 6 posemend_model_open_precision, ABI 7 posemend_model_projects_bones, ABI 8 posemend_model_filter
  // The full symbol table (not stripped): no function of train/ was linked in.
  ASSERT_EQ(run_command(std::string("nm -C ") + shell_quote(POSEMEND_CAPI_LIBRARY), &out), 0);
  for (const char* train_symbol : {"posemend::train_model(", "posemend::run_sweep(", "posemend::prepare_dataset(", "TrainConfig"})
    EXPECT_EQ(out.find(train_symbol), std::string::npos) << train_symbol;
  EXPECT_NE(out.find("posemend::StreamDenoiser::push("), std::string::npos);  // the check can see C++ names
  // And the link line names no train library: the Makefile generator's link.txt, or Ninja's
  // command for the target (scripts/test.sh uses Ninja).
  const std::string build = POSEMEND_CAPI_BUILD_DIR;
  const std::string link_txt = build + "/infer/capi/CMakeFiles/posemend_shared.dir/link.txt";
  std::string link;
  if (std::filesystem::exists(link_txt)) {
    link = read_text_file(link_txt);
  } else if (std::filesystem::exists(build + "/build.ninja")) {
    ASSERT_EQ(run_command("ninja -C " + shell_quote(build) + " -t commands posemend_shared", &out), 0) << out;
    // Every command that builds the target; the link is the one making the shared library, not
    // the symbolic links made after it.
    std::istringstream commands(out);
    for (std::string command; std::getline(commands, command);)
      if (command.find("-shared") != std::string::npos && command.find("libposemend.so") != std::string::npos) link = command;
  }
  ASSERT_TRUE(link.find("-shared") != std::string::npos && link.find("libposemend.so") != std::string::npos)
      << "no link command found for posemend_shared in " << build << ":\n" << link;
  EXPECT_EQ(link.find("posemend_train"), std::string::npos) << link;
  EXPECT_EQ(link.find("posemend_infer"), std::string::npos) << link;
  EXPECT_EQ(link.find("hdf5"), std::string::npos) << link;
  EXPECT_NE(link.find("posemend_runtime"), std::string::npos) << link;
}

// Issue 14: the engines' library needs no HDF5 beside it. readelf -d lists what the dynamic
// loader must find (ldd would also list what those need in turn, which HDF5 never is here).
TEST(CApiLibrary, NeedsNoHdf5) {
  std::string out;
  if (run_command("command -v readelf", &out) != 0) GTEST_SKIP() << "readelf not found (Debian: apt-get install binutils)";
  ASSERT_EQ(run_command(std::string("readelf -d ") + shell_quote(POSEMEND_CAPI_LIBRARY), &out), 0) << out;
  EXPECT_NE(out.find("(NEEDED)"), std::string::npos) << out;  // the check can see the list
  EXPECT_NE(out.find("libc.so"), std::string::npos) << out;
  EXPECT_EQ(out.find("hdf5"), std::string::npos) << out;
  EXPECT_EQ(out.find("libsz"), std::string::npos) << out;  // HDF5's szip, which it would bring
  // Nothing of HDF5 was linked statically either: no H5 function in the symbol table.
  if (run_command("command -v nm", &out) != 0) return;
  ASSERT_EQ(run_command(std::string("nm ") + shell_quote(POSEMEND_CAPI_LIBRARY), &out), 0);
  EXPECT_NE(out.find(" posemend_model_open"), std::string::npos);  // the check can see C names
  EXPECT_EQ(out.find(" H5"), std::string::npos) << "an HDF5 function (H5Fopen, H5open, ...) in libposemend";
}

// Issue 14: the engines' library links only the C++ runtime. No OpenMP library (libgomp, LLVM's
// libomp, Intel's libiomp) is in its dynamic section and no OpenMP entry point is left for the
// loader to find: the runtime libraries compile without OpenMP and nn runs its own threads
// (nn/threads.h).
TEST(CApiLibrary, NeedsNoOpenMpRuntime) {
  std::string out;
  if (run_command("command -v readelf", &out) != 0) GTEST_SKIP() << "readelf not found (Debian: apt-get install binutils)";
  ASSERT_EQ(run_command(std::string("readelf -d ") + shell_quote(POSEMEND_CAPI_LIBRARY), &out), 0) << out;
  EXPECT_NE(out.find("(NEEDED)"), std::string::npos) << out;  // the check can see the list
  EXPECT_NE(out.find("libstdc++"), std::string::npos) << out;
  for (const char* omp : {"libgomp", "libomp", "libiomp"}) EXPECT_EQ(out.find(omp), std::string::npos) << omp << " needed:\n" << out;
  if (run_command("command -v nm", &out) != 0) return;
  ASSERT_EQ(run_command(std::string("nm -D --undefined-only ") + shell_quote(POSEMEND_CAPI_LIBRARY), &out), 0) << out;
  EXPECT_NE(out.find("memcpy"), std::string::npos) << out;  // the check can see undefined names
  for (const char* omp : {"GOMP_", " omp_", "__kmpc_"}) EXPECT_EQ(out.find(omp), std::string::npos) << omp << " undefined:\n" << out;
}

// ------------------------------------------------------------------------------------------
// Installed package + C99 consumer.

// Installs the package into dir/prefix and builds the C99 consumer against it; returns the
// consumer's path ("" after a failed assertion).
std::string install_and_build_consumer(const std::string& dir) {
  const std::string consumer = test::build_c_consumer(
      {POSEMEND_CMAKE_COMMAND, POSEMEND_CAPI_BUILD_DIR, dir, "-DCMAKE_C_COMPILER=" + shell_quote(POSEMEND_C_COMPILER), ""});
  EXPECT_TRUE(std::filesystem::exists(dir + "/prefix/share/posemend/Posemend.cs"));
  return consumer;
}

TEST(CApiInstall, InstalledPackageBuildsAndRunsACConsumer) {
  POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS();
  const std::string dir = temp_dir("capi-install");
  std::string out;
  if (run_command(shell_quote(POSEMEND_CMAKE_COMMAND) + " --version", &out) != 0) GTEST_SKIP() << "cmake not runnable: " << out;
  const std::string consumer = install_and_build_consumer(dir);
  ASSERT_FALSE(consumer.empty());
  // The consumer finds the installed library, not the build tree's (its RUNPATH is the prefix).
  ASSERT_EQ(run_command("ldd " + shell_quote(consumer), &out), 0);
  EXPECT_NE(out.find(dir + "/prefix"), std::string::npos) << out;
  if (!std::string(POSEMEND_SANITIZER_PRELOAD).empty()) {
    // Run with the sanitizer runtimes preloaded, the uninstrumented consumer hangs at exit now and
    // then (seen in CI and here): libp11-kit's destructor (libhdf5 -> libcurl -> gnutls) waits in
    // freelocale for glibc's setlocale lock. The library's code under the sanitizers is what the
    // in-process tests above exercise; the release build runs this consumer.
    std::filesystem::remove_all(dir);
    GTEST_SKIP() << "sanitizer build: the installed package was built and linked; the C consumer runs in the release build only";
  }
  // As a user would: the trained model file exported with the command line first.
  const std::string h5 = dir + "/model.h5", model = dir + "/model.pmd";
  save_model(h5, test::fitted_resnet_file(synthetic_sequence(40), 64, 7, 3));
  ASSERT_EQ(run_command(shell_quote(test::posemend_binary()) + " export " + shell_quote(h5) + " --out " + shell_quote(model), &out), 0) << out;
  ASSERT_EQ(run_command(shell_quote(consumer) + " " + shell_quote(model), &out), 0) << out;
  EXPECT_NE(out.find("consumer ok: 30 frames streamed"), std::string::npos) << out;
  std::filesystem::remove_all(dir);
}

// The frames tests/capi/consumer/main.c streams (its figure(): a standing figure swaying in x,
// positions only, every joint tracked), through the library linked into this process with the
// consumer's options (One Euro); every streamed value in the consumer's order (per frame, per
// joint: position xyz, rotation xyzw).
std::vector<double> stream_as_the_consumer(const std::string& model_path) {
  static const float base[kJointCount][3] = {
      {0.00f, 1.00f, 0.0f},  {0.00f, 1.20f, 0.0f},  {0.00f, 1.45f, 0.01f}, {0.00f, 1.55f, 0.01f},
      {0.00f, 1.70f, 0.03f}, {0.18f, 1.43f, 0.0f},  {0.20f, 1.15f, 0.02f}, {0.21f, 0.90f, 0.05f},
      {-0.18f, 1.43f, 0.0f}, {-0.20f, 1.15f, 0.02f}, {-0.21f, 0.90f, 0.05f}, {0.10f, 0.95f, 0.0f},
      {0.11f, 0.53f, 0.02f}, {0.11f, 0.13f, 0.0f},  {-0.10f, 0.95f, 0.0f}, {-0.11f, 0.53f, 0.02f},
      {-0.11f, 0.13f, 0.0f}};
  posemend_model* model = nullptr;
  posemend_stream* stream = nullptr;
  posemend_options options;
  EXPECT_EQ(posemend_model_open(model_path.c_str(), &model), POSEMEND_OK) << posemend_last_error();
  EXPECT_EQ(posemend_options_default(&options), POSEMEND_OK);
  options.filter = POSEMEND_FILTER_ONE_EURO;
  if (model != nullptr) {
    EXPECT_EQ(posemend_stream_create(model, &options, &stream), POSEMEND_OK) << posemend_last_error();
  }
  std::vector<double> values;
  for (int f = 0; f < 30 && stream != nullptr; ++f) {
    std::array<posemend_joint, kJointCount> in{}, out{};
    const float sway = 0.05f * static_cast<float>(std::sin(0.2 * f));
    for (std::size_t j = 0; j < in.size(); ++j) {
      in[j].position[0] = base[j][0] + sway;
      in[j].position[1] = base[j][1];
      in[j].position[2] = base[j][2];
      in[j].confidence = 1.0f;
    }
    EXPECT_EQ(posemend_stream_push(stream, in.data(), out.data()), POSEMEND_OK) << posemend_last_error();
    for (const posemend_joint& j : out) {
      values.insert(values.end(), {j.position[0], j.position[1], j.position[2]});
      values.insert(values.end(), {j.rotation[0], j.rotation[1], j.rotation[2], j.rotation[3]});
    }
  }
  posemend_stream_destroy(stream);
  posemend_model_close(model);
  return values;
}

// The default build's library, now without OpenMP, in a C program of its own: with nn's thread
// count left to its default, or set through OMP_NUM_THREADS (which nn reads itself now) to 1 or 3,
// the consumer streams what this process's library streams on the same frames. The consumer prints
// each float with 9 significant digits, which is within 1e-8 of it for these values (under 2 m, or
// unit-quaternion components); the same library on the same CPU path computes the same bits, so
// anything above 1e-7 would be a real difference.
TEST(CApiInstall, TheConsumerStreamsTheSameValuesAtAnyThreadCount) {
  POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS();
  if (!std::string(POSEMEND_SANITIZER_PRELOAD).empty()) GTEST_SKIP() << "sanitizer build: the C consumer runs in the release build only";
  std::string out;
  if (run_command(shell_quote(POSEMEND_CMAKE_COMMAND) + " --version", &out) != 0) GTEST_SKIP() << "cmake not runnable: " << out;
  const std::string dir = temp_dir("capi-threads");
  const std::string consumer = install_and_build_consumer(dir);
  ASSERT_FALSE(consumer.empty());
  const std::string model = dir + "/model.pmd";
  write_random_model(model, synthetic_sequence(40));
  const std::vector<double> expected = stream_as_the_consumer(model);
  ASSERT_EQ(expected.size(), 30u * 17u * 7u);
  for (const char* env : {"env -u OMP_NUM_THREADS", "env OMP_NUM_THREADS=1", "env OMP_NUM_THREADS=3"}) {
    const std::string values = dir + "/values.txt";
    const std::string cmd = std::string(env) + " " + shell_quote(consumer) + " " + shell_quote(model) + " " + shell_quote(values);
    ASSERT_EQ(run_command(cmd, &out), 0) << cmd << "\n" << out;
    EXPECT_NE(out.find("consumer ok: 30 frames streamed"), std::string::npos) << out;
    const std::vector<double> got = test::read_consumer_values(values);
    ASSERT_EQ(got.size(), expected.size()) << env;
    double worst = 0;
    for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::abs(got[i] - expected[i]));
    EXPECT_LE(worst, 1e-7) << env;
  }
  std::filesystem::remove_all(dir);
}

// The default build's library on CPUs other than this one (issue 14): under Debian's qemu-user
// emulating a Haswell (AVX2, no AVX-512: the avx2 path) and a Nehalem (no AVX: the portable
// path), the installed C consumer streams the same 30 frames; qemu stops with SIGILL on any
// instruction the emulated CPU lacks. The sum of the streamed positions (510 values near 1 m)
// agrees with this CPU's within 1e-5 relative: the paths differ only in the rounding of the
// products (the network's outputs differ by ~1e-6 relative; tests/test_nn_dispatch.cpp).
TEST(CApiInstall, TheConsumerRunsOnHaswellAndOnACpuWithoutAvxUnderQemu) {
#ifdef POSEMEND_NATIVE_BUILD
  GTEST_SKIP() << "a -march=native build (POSEMEND_NATIVE=ON) runs on this CPU kind only";
#endif
  POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS();
  if (POSEMEND_TEST_ASAN) GTEST_SKIP() << "ASan's shadow memory does not run under qemu-user";
  std::string out;
  if (run_command("command -v qemu-x86_64", &out) != 0) {
    GTEST_SKIP() << "qemu-x86_64 not found (Debian: apt-get install qemu-user; scripts/setup.sh installs it)";
  }
  if (run_command(shell_quote(POSEMEND_CMAKE_COMMAND) + " --version", &out) != 0) GTEST_SKIP() << "cmake not runnable: " << out;
  const std::string dir = temp_dir("capi-qemu");
  const std::string consumer = install_and_build_consumer(dir);
  ASSERT_FALSE(consumer.empty());
  const std::string model = dir + "/model.pmd";
  write_random_model(model, synthetic_sequence(40));
  const auto checksum = test::consumer_checksum;
  ASSERT_EQ(run_command(shell_quote(consumer) + " " + shell_quote(model), &out), 0) << out;
  const double here = checksum(out);
  ASSERT_TRUE(std::isfinite(here)) << out;
  for (const char* cpu : {"Haswell", "Nehalem"}) {
    const std::string cmd = "env -u POSEMEND_ISA qemu-x86_64 -cpu " + std::string(cpu) + " " + shell_quote(consumer) + " " +
                            shell_quote(model) + " 2>&1";
    EXPECT_EQ(run_command(cmd, &out), 0) << cmd << "\n" << out;
    EXPECT_NE(out.find("consumer ok: 30 frames streamed"), std::string::npos) << cpu << ": " << out;
    EXPECT_NEAR(checksum(out), here, 1e-5 * std::abs(here)) << cpu << ": " << out;
  }
  std::filesystem::remove_all(dir);
}

// ------------------------------------------------------------------------------------------
// C# binding under Mono on a real recording.

std::vector<posemend_joint> read_frames_csv(const std::string& path) {
  std::vector<posemend_joint> out;
  std::istringstream lines(read_text_file(path));
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line.rfind("frame", 0) == 0) continue;
    std::istringstream cells(line);
    std::string cell;
    std::vector<float> v;
    while (std::getline(cells, cell, ',')) v.push_back(std::stof(cell));
    EXPECT_EQ(v.size(), 10u) << line;
    if (v.size() != 10) break;
    posemend_joint j{};
    for (int k = 0; k < 3; ++k) j.position[k] = v[u(2 + k)];
    for (int k = 0; k < 4; ++k) j.rotation[k] = v[u(5 + k)];
    j.confidence = v[9];
    out.push_back(j);
  }
  return out;
}

TEST(CApiCSharp, MonoBindingStreamsARealRecordingLikeStreamDenoiser) {
  POSEMEND_SKIP_WITHOUT_EXTERNAL_PROGRAMS();
  POSEMEND_REQUIRE_SHARED(msr, "data/kinect/msr-action3d/a01_s01_e01_skeleton3D.txt");
  std::string out;
  if (run_command("command -v mcs && command -v mono", &out) != 0)
    GTEST_SKIP() << "mcs or mono not found (Debian: apt-get install mono-mcs mono-runtime)";
  const std::string dir = temp_dir("capi-csharp");
  const MsrRecording rec = read_msr(msr, read_msr_mapping(test::source_dir() + "/configs/skeletons/msr_action3d.tsv"));
  const PoseSequence& seq = rec.sequence;
  ASSERT_GT(seq.frames, 10);
  // Frames in the Unity convention, float-rounded, one line per joint.
  {
    std::ostringstream csv;
    csv.precision(9);
    csv << "frame,joint,x,y,z,qx,qy,qz,qw,confidence\n";
    for (int f = 0; f < seq.frames; ++f) {
      const auto c = c_frame(seq, f, Convention::kUnity);
      for (int j = 0; j < kJointCount; ++j) {
        const posemend_joint& p = c[u(j)];
        csv << f << ',' << j << ',' << p.position[0] << ',' << p.position[1] << ',' << p.position[2] << ',' << p.rotation[0] << ','
            << p.rotation[1] << ',' << p.rotation[2] << ',' << p.rotation[3] << ',' << p.confidence << '\n';
      }
    }
    write_file_atomically(dir + "/in.csv", csv.str());
  }
  const std::string exe = dir + "/Test.exe";
  ASSERT_EQ(run_command("mcs -nologo -warnaserror -out:" + shell_quote(exe) + " " + shell_quote(test::source_dir() + "/tests/capi/csharp/Test.cs") + " " +
                            shell_quote(test::source_dir() + "/infer/Posemend.cs"),
                        &out),
            0)
      << out;
  // Mono itself leaks at exit: a hello-world leaks about 4 KB, all allocated through its own
  // allocator wrappers (monoeg_malloc, monoeg_g_calloc, monoeg_realloc). Only stacks through those
  // are ignored, so a leak of libposemend called from C# is still reported (checked with a leaking
  // ASan-built library called through P/Invoke: LeakSanitizer reports it and mono exits 1).
  const std::string lsan = dir + "/lsan_mono.supp";
  write_file_atomically(lsan, "leak:monoeg_\n");
  // The paper's network and the live formulation (residual, window 4; ABI 4).
  for (const bool live : {false, true}) {
    SCOPED_TRACE(live ? "live model" : "paper model");
    const std::string model = dir + (live ? "/live.pmd" : "/model.pmd");
    if (live) {
      write_artifact(model, test::fitted_formulation_file(synthetic_sequence(90), live_formulation(), 48, 11, 5), ArtifactPrecision::kFp32);
    } else {
      write_random_model(model, synthetic_sequence(60));
    }
    ASSERT_EQ(run_command(sanitizer_env(lsan) + "LD_LIBRARY_PATH=" + shell_quote(POSEMEND_CAPI_LIBRARY_DIR) + " mono " + shell_quote(exe) + " " + shell_quote(model) +
                              " " + shell_quote(dir + "/in.csv") + " " + shell_quote(dir + "/out.csv"),
                          &out),
              0)
        << out;
    EXPECT_NE(out.find("csharp ok: " + std::to_string(seq.frames) + " frames"), std::string::npos) << out;
    EXPECT_NE(out.find("csharp bodies ok"), std::string::npos) << out;
    EXPECT_NE(out.find(live ? "model inputs 512 outputs 112 window 4 lookahead 0 residual 1 bone 1 projects 1 filter OneEuro 4/64"
                            : "model inputs 112 outputs 112 window 1 lookahead 0 residual 0 bone 0 projects 0 filter SgCausal 1/0"),
              std::string::npos)
        << out;
    // The C# output equals StreamDenoiser (sg-causal) on the same float frames, mirrored back:
    // exactly for the paper's model (as every CApi test), within kLiveTolerance for the live one.
    const std::vector<posemend_joint> got = read_frames_csv(dir + "/out.csv");
    ASSERT_EQ(got.size(), u(seq.frames * kJointCount));
    const Denoiser d = Denoiser::load(model);
    FilterSettings f;
    f.kind = FilterSettings::Kind::kSgCausal;
    EXPECT_LE(max_difference(got, reference_stream(d, f, float_rounded(seq)), Convention::kUnity), live ? kLiveTolerance : 0.0);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace posemend::test_capi
