// The sensor noise model's parameters (mocap/sensor_noise.h) as JSON: the format of
// configs/noise/*.json that `posemend fit-noise` writes and `prepare`/`evaluate` read.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

#include "core/json_config.h"
#include "mocap/noise.h"
#include "mocap/sensor_noise.h"

namespace posemend {

// Reads the parameters through ConfigNode: unknown keys and bad values throw InputError naming
// `file` and the JSON path; `reference` collects every key's default and description.
SensorNoiseParams sensor_noise_from_json(const nlohmann::json* j, const std::string& file,
                                         ConfigReference* reference = nullptr);
// Every field, in the layout sensor_noise_from_json reads.
nlohmann::json sensor_noise_to_json(const SensorNoiseParams& params);
// The paper's feature-space noise (mocap/noise.h) from the keys `occlusion` and `displacement`
// of `node` (other keys are the caller's; it calls finish()). The fields of `params` are the
// defaults; the result is checked with NoiseParams::validate (InputError naming the JSON path).
void read_noise_params(ConfigNode& node, NoiseParams& params);
// {"occlusion": {...}, "displacement": {...}}, as read_noise_params reads them.
nlohmann::json noise_params_to_json(const NoiseParams& params);

// read_json_file + sensor_noise_from_json.
SensorNoiseParams read_sensor_noise_file(const std::string& path);

}  // namespace posemend
