// The typed settings: each enum's one spelling (core/enum_names.h) and its JSON glue
// (infer/settings_json.h, train/noise_config.h); unknown values are errors everywhere, the
// denoiser included; the viewer's pipeline.js reads the same strings.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "core/error.h"
#include "infer/denoiser.h"
#include "infer/model_file.h"
#include "infer/settings_json.h"
#include "mocap/filter_settings.h"
#include "mocap/motion_source.h"
#include "mocap/noise.h"
#include "mocap/pipeline.h"
#include "mocap/pose_csv.h"
#include "support/test_models.h"
#include "support/test_support.h"
#include "support/walking_figure.h"
#include "train/noise_config.h"

namespace posemend::test_settings {
namespace {

template <class E, std::size_t N>
void expect_round_trip(const EnumNames<E, N>& names) {
  for (std::size_t i = 0; i < N; ++i) {
    const auto e = static_cast<E>(i);
    EXPECT_EQ(names.parse(names.name(e)), e) << names.what;
  }
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(Settings, EveryEnumValueHasOneSpellingThatParsesBack) {
  expect_round_trip(kWaistAlignmentNames);
  expect_round_trip(kScaleModeNames);
  expect_round_trip(kFilterNames);
  expect_round_trip(kNoiseVariantNames);
  expect_round_trip(kMotionFormatNames);
  expect_round_trip(kConventionNames);
  EXPECT_EQ(parse_convention(convention_name(Convention::kUnity)), Convention::kUnity);
  for (std::size_t i = 0; i < kMotionFormatDescriptions.size(); ++i) EXPECT_FALSE(kMotionFormatDescriptions[i].empty()) << i;
  EXPECT_EQ(kScaleModeNames.name(ScaleMode::kRunningMedian), "running-median");
  EXPECT_EQ(kFilterNames.name(FilterSettings::Kind::kSgCausal), "sg-causal");
}

TEST(Settings, AnUnknownNameIsAnErrorListingTheSpellings) {
  EXPECT_EQ(error_of([] { kScaleModeNames.parse("median"); }),
            "unknown scale mode 'median', expected first-frame or running-median");
  EXPECT_EQ(error_of([] { kFilterNames.parse("kalman"); }), "unknown filter 'kalman', expected none, sg, sg-causal or one-euro");
  EXPECT_EQ(error_of([] { kWaistAlignmentNames.parse(""); }), "unknown alignment '', expected full or heading");
  EXPECT_EQ(error_of([] { parse_convention("left"); }), "convention 'left', expected native or unity");
  EXPECT_THROW(kScaleModeNames.name(static_cast<ScaleMode>(7)), std::logic_error);
  PipelineSettings bad;
  bad.scale = static_cast<ScaleMode>(2);
  EXPECT_THROW(bad.validate(), std::invalid_argument);
  EXPECT_NO_THROW(PipelineSettings{}.validate());
}

TEST(Settings, PipelineSettingsRoundTripThroughJson) {
  for (const WaistAlignment a : {WaistAlignment::kFull, WaistAlignment::kHeading})
    for (const ScaleMode s : {ScaleMode::kFirstFrame, ScaleMode::kRunningMedian}) {
      const nlohmann::json j = pipeline_settings_to_json({a, s});
      ConfigNode n(&j, "p.json", "", nullptr);
      const PipelineSettings back = read_pipeline_settings(n);
      n.finish();
      EXPECT_EQ(back.alignment, a);
      EXPECT_EQ(back.scale, s);
    }
  // Every default is the type's: an empty object reads as PipelineSettings{}.
  const nlohmann::json empty = nlohmann::json::object();
  ConfigNode n(&empty, "p.json", "", nullptr);
  const PipelineSettings d = read_pipeline_settings(n);
  EXPECT_EQ(d.alignment, PipelineSettings{}.alignment);
  EXPECT_EQ(d.scale, PipelineSettings{}.scale);
}

TEST(Settings, ModelPipelineRoundTripsAndRejectsUnknownValues) {
  const ModelPipeline m{{WaistAlignment::kHeading, ScaleMode::kRunningMedian}, 15};
  const ModelPipeline back = read_model_pipeline(model_pipeline_to_json(m), "m.h5 (pipeline)");
  EXPECT_EQ(back.settings.alignment, WaistAlignment::kHeading);
  EXPECT_EQ(back.settings.scale, ScaleMode::kRunningMedian);
  EXPECT_EQ(back.fps, 15);
  nlohmann::json bad = model_pipeline_to_json(m);
  bad["scale"] = "median";
  EXPECT_EQ(error_of([&] { read_model_pipeline(bad, "m.h5 (pipeline)"); }),
            "m.h5 (pipeline): error: /scale: expected one of first-frame, running-median, got \"median\"");
}

TEST(Settings, ModelSpecRoundTripsThroughJsonWithTheTypesDefaults) {
  nn::ModelSpec s;
  s.kind = nn::ModelKind::simple;
  s.width = 24;
  s.blocks = 3;
  s.activation = {nn::ActivationKind::elu, 0.5f};
  s.init = nn::Init::glorot;
  s.zscore = false;
  const nlohmann::json j = model_spec_to_json(s);
  ConfigNode n(&j, "a.json", "", nullptr);
  const nn::ModelSpec back = read_model_spec(n);
  n.finish();
  EXPECT_EQ(model_spec_to_json(back), j);
  const nlohmann::json empty = nlohmann::json::object();
  ConfigNode e(&empty, "a.json", "", nullptr);
  EXPECT_EQ(model_spec_to_json(read_model_spec(e)), model_spec_to_json(nn::ModelSpec{}));
}

TEST(Settings, NoiseParamsRoundTripThroughJson) {
  NoiseParams p;
  p.occlusion_prob = 0.3;
  p.occluded_min = 2;
  p.occluded_max = 5;
  p.displacement_prob = 0.1;
  p.sigma = 0.05;
  p.sigma_rot_rad = 0.1;
  const nlohmann::json j = noise_params_to_json(p);
  ConfigNode n(&j, "n.json", "", nullptr);
  NoiseParams back;
  read_noise_params(n, back);
  n.finish();
  EXPECT_EQ(noise_params_to_json(back), j);
  EXPECT_DOUBLE_EQ(back.sigma_rot_rad, 0.1);
}

// The Savitzky-Golay window has one rule and one message, whichever way it arrives.
TEST(Settings, FilterSettingsValidateWithSavgolsMessage) {
  FilterSettings f;
  EXPECT_EQ(f.sg_window, kDefaultSavgolWindow);
  EXPECT_NO_THROW(f.validate());
  f.sg_window = 6;
  EXPECT_EQ(error_of([&] { f.validate(); }), error_of([] { validate_savgol(6, 2); }));
  EXPECT_EQ(error_of([&] { f.validate(); }), "Savitzky-Golay: window length must be odd and >= 3, got 6");
  f = {};
  f.one_euro.beta = -1;
  EXPECT_EQ(error_of([&] { f.validate(); }), "One Euro: beta must be finite and >= 0, got -1.000000");
}

// The denoiser reads the model's pipeline through the one reader: an unknown scale mode in a
// model built in memory used to be taken silently as first-frame.
TEST(Settings, DenoiserRefusesAnUnknownScaleMode) {
  const PoseSequence walk = test::walking_figure(40, 30.0);
  ModelFile m = test::fitted_resnet_file(walk, 16, 1, 2);
  EXPECT_EQ(Denoiser(m).pipeline().scale, ScaleMode::kFirstFrame);
  m.pipeline["scale"] = "running-median";
  EXPECT_EQ(Denoiser(m).pipeline().scale, ScaleMode::kRunningMedian);
  m.pipeline["scale"] = "median";
  EXPECT_EQ(error_of([&] { Denoiser d(m); }),
            "model (pipeline): error: /scale: expected one of first-frame, running-median, got \"median\"");
  m.pipeline["scale"] = "first-frame";
  m.pipeline["alignment"] = 3;
  EXPECT_THROW(Denoiser d(m), InputError);
}

// pipeline.js (the browser port) reads the ONNX metadata: it must accept exactly the strings the
// exporter writes.
TEST(Settings, TheViewersPipelineReadsTheSameSpellings) {
  std::ifstream in(test::source_dir() + "/infer/viewer/pipeline.js");
  ASSERT_TRUE(in) << "infer/viewer/pipeline.js not found under " << test::source_dir();
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string js = ss.str();
  for (const auto name : kScaleModeNames.names) EXPECT_NE(js.find("scale !== '" + std::string(name) + "'"), std::string::npos) << name;
  for (const auto name : kWaistAlignmentNames.names)
    EXPECT_NE(js.find("alignment !== '" + std::string(name) + "'"), std::string::npos) << name;
  EXPECT_NE(js.find("meta.scale ?? '" + std::string(kScaleModeNames.name(PipelineSettings{}.scale)) + "'"), std::string::npos);
  EXPECT_NE(js.find("meta.alignment ?? '" + std::string(kWaistAlignmentNames.name(PipelineSettings{}.alignment)) + "'"),
            std::string::npos);
}

}  // namespace
}  // namespace posemend::test_settings
