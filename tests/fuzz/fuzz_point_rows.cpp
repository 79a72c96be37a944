// Sensor point rows (`--layout NAME`, mocap/point_rows.h), read in every shipped layout
// (configs/skeletons/, or the folder $POSEMEND_FUZZ_SKELETONS) as `denoise` and `convert` do:
// rows, then Kinect17 and back into the camera frame. An accepted input must give whole frames
// and finite poses.
#include <memory>
#include <vector>

#include "fuzz/fuzz_common.h"
#include "mocap/motion_source.h"
#include "mocap/point_rows.h"

namespace {
std::vector<posemend::PointMapping> g_layouts;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  posemend::MotionSourceOptions o;
  o.mapping_dir = posemend::fuzz::env_or("POSEMEND_FUZZ_SKELETONS", POSEMEND_SOURCE_DIR "/configs/skeletons");
  for (const char* name : posemend::kPointLayouts) g_layouts.push_back(posemend::read_layout_mapping(name, o));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  const std::string_view text = fuzz::as_text(data, size);
  for (const PointMapping& m : g_layouts) {
    fuzz::rejecting_input_errors([&] {
      const SensorPoints p = parse_point_rows(text, "fuzz.txt", m);
      fuzz::require(p.camera.size() == static_cast<std::size_t>(p.frames) * static_cast<std::size_t>(m.point_count()),
                    "whole frames");
      const PoseSequence s = map_sensor_points(p, m, "fuzz", 30.0);
      const PoseSequence cam = to_camera_frame(s, m);
      for (std::size_t i = 0; i < s.position_m.size(); ++i)
        fuzz::require(s.position_m[i].allFinite() && s.rotation[i].coeffs().allFinite() && cam.position_m[i].allFinite(),
                      "finite poses");
    });
  }
  return 0;
}
