// The JSON skeleton formats (infer/sensor_json.h): every input as one OpenPose frame and as an
// Azure Kinect offline-processor file, with the shipped layouts, as `denoise` reads them.
#include <memory>

#include "core/json_config.h"
#include "fuzz/fuzz_common.h"
#include "infer/sensor_json.h"

namespace {
std::unique_ptr<posemend::PointMapping> g_openpose, g_azure;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  posemend::MotionSourceOptions o;
  o.mapping_dir = posemend::fuzz::env_or("POSEMEND_FUZZ_SKELETONS", POSEMEND_SOURCE_DIR "/configs/skeletons");
  g_openpose = std::make_unique<posemend::PointMapping>(posemend::read_layout_mapping("openpose-body25", o));
  g_azure = std::make_unique<posemend::PointMapping>(posemend::read_layout_mapping("azure-kinect", o));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  const std::string_view text = fuzz::as_text(data, size);
  if (fuzz::json_nesting_depth(text) > fuzz::kMaxJsonDepth) return 0;
  fuzz::rejecting_input_errors([&] {
    const nlohmann::json doc = parse_json_text(text, "fuzz.json");
    fuzz::rejecting_input_errors([&] {
      SensorPoints p;
      append_openpose_frame(doc, "fuzz.json", *g_openpose, p);
      fuzz::require(p.frames == 1 && p.camera.size() == 25 && p.present.size() == 1, "one frame of 25 points");
      (void)map_sensor_points(p, *g_openpose, "fuzz", 30.0);
    });
    fuzz::rejecting_input_errors([&] {
      const AzureKinectRecording r = parse_azure_kinect_json(doc, "fuzz.json", *g_azure);
      fuzz::require(r.points.camera.size() == static_cast<std::size_t>(r.points.frames) * 32, "whole frames");
      fuzz::require(r.fps == 0 || (r.fps >= 0.1 && r.fps <= 1e4), "a plausible rate");
      if (r.points.frames > 0) (void)map_sensor_points(r.points, *g_azure, "fuzz", 30.0);
    });
  });
  return 0;
}
