#include "cli/motion_options.h"

#include "cli/config_dir.h"
#include "mocap/limits.h"

namespace posemend::cli {

std::vector<std::string> motion_value_options() {
  return {"--input-format", "--layout", "--input-fps", "--mapping", "--bvh-units"};
}

MotionSourceOptions motion_options(const Args& a) {
  MotionSourceOptions o;
  o.mapping_dir = config_dir() + "/skeletons";
  o.mapping_file = a.get("--mapping");
  o.bvh_metres_per_unit = a.bvh_units(o.bvh_metres_per_unit);
  o.strict = a.has("--strict");
  if (a.has("--input-format")) o.format = parse_motion_format(a.get("--input-format"));
  o.layout = a.get("--layout");
  if (a.has("--input-fps")) {
    o.sensor_fps = a.get_double("--input-fps", 0, limits::kMinRateHz, limits::kMaxRateHz, "Hz");
    o.csv_fps = o.sensor_fps;
  }
  return o;
}

bool output_in_sensor_frame(const Args& a, const LoadedMotion& m) { return m.points != nullptr && !a.has("--convention"); }

}  // namespace posemend::cli
