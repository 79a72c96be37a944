#include "train/noise_config.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/error.h"

namespace posemend {

namespace {

std::size_t uj(int j) { return static_cast<std::size_t>(j); }

// One number per joint, keyed by joint name; the waist is left out when `with_waist` is false
// (it is never occluded and has no parent).
void read_per_joint(ConfigNode& parent, const std::string& key, std::array<double, kJointCount>& values, bool with_waist, double max,
                    const std::string& what) {
  ConfigNode n = parent.child(key);
  for (int j = with_waist ? 0 : 1; j < kJointCount; ++j) {
    const std::string name(kJointNames[uj(j)]);
    values[uj(j)] = n.number(name, values[uj(j)], what + " of " + name, 0, max);
  }
  n.finish();
}

nlohmann::json per_joint_json(const std::array<double, kJointCount>& values, bool with_waist) {
  nlohmann::json o = nlohmann::json::object();
  for (int j = with_waist ? 0 : 1; j < kJointCount; ++j) o[std::string(kJointNames[uj(j)])] = values[uj(j)];
  return o;
}

// Each element of o's array `key`, when o has one, read by `read` from a node of its own (in
// `file`, at the JSON path key/index; its unknown keys are errors); an element that is not an object is
// an error naming its index and the `shape` expected.
template <class Read>
void for_each_object(ConfigNode& o, const std::string& file, const std::string& key, const std::string& what, const std::string& shape,
                     Read read) {
  if (!o.has(key)) return;
  const nlohmann::json& a = o.array(key, what);
  for (std::size_t k = 0; k < a.size(); ++k) {
    const std::string index = "/" + std::to_string(k);
    if (!a[k].is_object()) o.fail(key + index, "expected an object " + shape);
    ConfigNode e(&a[k], file, o.path_of(key) + index, nullptr);
    read(e);
    e.finish();
  }
}

// A weight that must be given (no default): a number in [0, 1e6].
double required_weight(ConfigNode& e, const std::string& what) {
  const double w = e.number("weight", -1, what, 0, 1e6);
  if (w < 0) e.fail("weight", "missing, expected a number >= 0");
  return w;
}

const std::array<const char*, 4> kLimbNames = {"left_arm", "right_arm", "left_leg", "right_leg"};  // kSensorLimbs' order

nlohmann::json limb_json(const std::array<double, 4>& v) {
  nlohmann::json o = nlohmann::json::object();
  for (std::size_t l = 0; l < kLimbNames.size(); ++l) o[kLimbNames[l]] = v[l];
  return o;
}

}  // namespace

SensorNoiseParams sensor_noise_from_json(const nlohmann::json* j, const std::string& file, ConfigReference* reference) {
  SensorNoiseParams p;
  p.run_length_pmf = {1.0};
  ConfigNode root(j, file, "", reference);
  root.string("source", "", "where the parameters come from (free text, e.g. the fit-noise command that wrote them)");
  p.fps = root.number("fps", p.fps, "frame rate the parameters describe, Hz (run lengths and jitter_rho are per frame at it)", 1e-3, 1e4);
  {
    ConfigNode o = root.child("occlusion");
    read_per_joint(o, "rate", p.occlusion_rate, false, 1, "stationary share of frames in which the joint is occluded");
    p.run_length_pmf = o.numbers("run_length_pmf", p.run_length_pmf,
                                 "P(occlusion run = k frames), k = 1..size; the last entry is the tail >= size (sums to 1)");
    if (p.run_length_pmf.empty()) o.fail("run_length_pmf", "expected at least one probability");
    double sum = 0;
    for (std::size_t k = 0; k < p.run_length_pmf.size(); ++k) {
      if (!(p.run_length_pmf[k] >= 0 && p.run_length_pmf[k] <= 1))
        o.fail("run_length_pmf/" + std::to_string(k), "expected a probability in [0, 1], got " + std::to_string(p.run_length_pmf[k]));
      sum += p.run_length_pmf[k];
    }
    if (std::abs(sum - 1) > 1e-6) o.fail("run_length_pmf", "expected probabilities summing to 1, they sum to " + std::to_string(sum));
    p.run_length_tail_mean = o.number("run_length_tail_mean", p.run_length_tail_mean,
                                      "mean excess length of the tail entry's runs beyond its size, frames (geometric)", 0, 1e6);
    read_per_joint(o, "chain_coupling", p.chain_coupling, false, 1, "P(occluded | parent occluded in the same frame)");
    p.limb_dropout_rate = o.number("limb_dropout_rate", p.limb_dropout_rate,
                                   "per-frame probability that a whole limb (arm from the shoulder, leg from the hip) starts a dropout", 0, 1);
    {
      ConfigNode f = o.child("limb_dropout_factor");
      for (std::size_t l = 0; l < kLimbNames.size(); ++l)
        p.limb_dropout_factor[l] = f.number(kLimbNames[l], p.limb_dropout_factor[l], "factor on limb_dropout_rate for this limb", 0, 1e6);
      f.finish();
    }
    p.burst_rate = o.number("burst_rate", p.burst_rate, "per-frame probability that a burst (several joints lost at once) starts", 0, 1);
    read_per_joint(o, "burst_joint_prob", p.burst_joint_prob, false, 1, "probability that a burst takes the joint");
    for_each_object(o, file, "burst_kinds", "the kinds a burst is (instead of burst_joint_prob)", "{\"weight\": w, \"joint_prob\": {...}}",
                    [&](ConfigNode& e) {
                      SensorBurstKind kind;
                      kind.weight = required_weight(e, "relative frequency of the kind among the kinds");
                      read_per_joint(e, "joint_prob", kind.joint_prob, false, 1, "probability that a burst of this kind takes the joint");
                      p.burst_kinds.push_back(kind);
                    });
    p.burst_min_joints = static_cast<int>(o.integer("burst_min_joints", p.burst_min_joints,
                                                    "a burst taking fewer joints takes none (0: every burst counts)", 0, 16));
    p.group_rate = o.number("group_rate", p.group_rate,
                            "per-frame probability that a group (a pair or a triple of joints lost together) starts; 0: no groups", 0, 1);
    p.group_size_pmf =
        o.numbers("group_size_pmf", p.group_size_pmf, "P(a group takes k joints), k = 2..size + 1 (sums to 1 when group_rate > 0)");
    double group_sum = 0;
    for (std::size_t k = 0; k < p.group_size_pmf.size(); ++k) {
      if (!(p.group_size_pmf[k] >= 0 && p.group_size_pmf[k] <= 1))
        o.fail("group_size_pmf/" + std::to_string(k), "expected a probability in [0, 1], got " + std::to_string(p.group_size_pmf[k]));
      group_sum += p.group_size_pmf[k];
    }
    for_each_object(
        o, file, "group_patterns", "the sets of joints a group takes (instead of group_size_pmf and group_joint_weight)",
        "{\"joints\": [...], \"weight\": w}", [&](ConfigNode& e) {
          SensorGroupPattern g;
          for (const std::string& name : e.strings("joints", {}, "the joints the pattern takes (not the waist, none the parent of another)")) {
            const auto it = std::find(kJointNames.begin(), kJointNames.end(), name);
            if (it == kJointNames.end() || it == kJointNames.begin())
              e.fail("joints", "expected Kinect17 joint names other than the waist, got '" + name + "'");
            const int joint = static_cast<int>(it - kJointNames.begin());
            if (std::find(g.joints.begin(), g.joints.end(), joint) != g.joints.end()) e.fail("joints", "'" + name + "' is named twice");
            g.joints.push_back(joint);
          }
          if (g.joints.empty()) e.fail("joints", "expected at least one joint");
          g.weight = required_weight(e, "relative frequency of the pattern among the patterns");
          p.group_patterns.push_back(std::move(g));
        });
    const bool by_weight = p.group_rate > 0 && p.group_patterns.empty();
    if (by_weight && (p.group_size_pmf.empty() || std::abs(group_sum - 1) > 1e-6))
      o.fail("group_size_pmf", "expected probabilities summing to 1 (group_rate is > 0), they sum to " + std::to_string(group_sum));
    read_per_joint(o, "group_joint_weight", p.group_joint_weight, false, 1e6, "weight with which a group takes the joint");
    double weight_sum = 0;
    for (double w : p.group_joint_weight) weight_sum += w;
    if (by_weight && !(weight_sum > 0)) o.fail("group_joint_weight", "expected a weight > 0 for some joint (group_rate is > 0)");
    o.finish();
  }
  {
    ConfigNode n = root.child("jitter");
    read_per_joint(n, "sigma_m", p.jitter_sigma_m, true, 1, "std of the AR(1) positional jitter per axis, metres,");
    p.jitter_rho2 = n.number("rho2", p.jitter_rho2, "lag-2 coefficient of an AR(2) jitter at fps (0: the AR(1) of rho)", -1, 1);
    if (p.jitter_rho2 == 0) {
      p.jitter_rho = n.number("rho", p.jitter_rho, "lag-1 coefficient of the jitter at fps ([0, 1) for an AR(1))", 0, 0.999999);
    } else {
      p.jitter_rho = n.number("rho", p.jitter_rho, "lag-1 coefficient of the jitter at fps ([0, 1) for an AR(1))", -2, 2);
      if (!sensor_jitter_ar2_valid(p.jitter_rho, p.jitter_rho2))
        n.fail("rho2", "expected rho and rho2 to make a stationary AR(2) with complex poles or real poles in [0, 1), got rho " +
                           std::to_string(p.jitter_rho) + ", rho2 " + std::to_string(p.jitter_rho2));
    }
    p.jitter_white_share = n.number("white_share", p.jitter_white_share,
                                    "share of the jitter's variance that is white, on top of the AR process (0: none)", 0, 0.999999);
    p.jitter_parent_correlation =
        n.number("parent_correlation", p.jitter_parent_correlation,
                 "correlation of a joint's jitter with its parent's (neighbouring joints move together; 0: independent)", 0, 0.999999);
    p.jitter_depth_slope = n.number("depth_slope", p.jitter_depth_slope, "relative growth of the jitter std per metre of depth", -10, 10);
    p.jitter_ref_depth_m = n.number("ref_depth_m", p.jitter_ref_depth_m, "depth at which sigma_m holds, metres", 0, 100);
    n.finish();
  }
  p.bone_length_sigma = root.number("bone_length_sigma", p.bone_length_sigma, "relative std of the per-frame bone-length jitter", 0, 1);
  root.finish();
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    throw InputError({file, 0, 0}, std::string("/: ") + e.what());
  }
  return p;
}

nlohmann::json sensor_noise_to_json(const SensorNoiseParams& p) {
  nlohmann::json j;
  j["fps"] = p.fps;
  j["occlusion"] = {{"rate", per_joint_json(p.occlusion_rate, false)},
                    {"run_length_pmf", p.run_length_pmf},
                    {"run_length_tail_mean", p.run_length_tail_mean},
                    {"chain_coupling", per_joint_json(p.chain_coupling, false)},
                    {"limb_dropout_rate", p.limb_dropout_rate},
                    {"limb_dropout_factor", limb_json(p.limb_dropout_factor)},
                    {"burst_rate", p.burst_rate},
                    {"burst_joint_prob", per_joint_json(p.burst_joint_prob, false)}};
  j["jitter"] = {{"sigma_m", per_joint_json(p.jitter_sigma_m, true)},
                 {"rho", p.jitter_rho},
                 {"depth_slope", p.jitter_depth_slope},
                 {"ref_depth_m", p.jitter_ref_depth_m}};
  // The later parameters only when they are used, so that an older model's parameters write the
  // same JSON as before (it is stored in prepared files).
  if (p.burst_min_joints > 0) j["occlusion"]["burst_min_joints"] = p.burst_min_joints;
  if (!p.burst_kinds.empty()) {
    nlohmann::json a = nlohmann::json::array();
    for (const SensorBurstKind& k : p.burst_kinds) a.push_back({{"weight", k.weight}, {"joint_prob", per_joint_json(k.joint_prob, false)}});
    j["occlusion"]["burst_kinds"] = a;
  }
  if (p.group_rate > 0) j["occlusion"]["group_rate"] = p.group_rate;
  if (p.group_rate > 0 && p.group_patterns.empty()) {
    j["occlusion"]["group_size_pmf"] = p.group_size_pmf;
    j["occlusion"]["group_joint_weight"] = per_joint_json(p.group_joint_weight, false);
  }
  if (!p.group_patterns.empty()) {
    nlohmann::json a = nlohmann::json::array();
    for (const SensorGroupPattern& g : p.group_patterns) {
      nlohmann::json names = nlohmann::json::array();
      for (int joint : g.joints) names.push_back(std::string(kJointNames[uj(joint)]));
      a.push_back({{"joints", names}, {"weight", g.weight}});
    }
    j["occlusion"]["group_patterns"] = a;
  }
  if (p.jitter_rho2 != 0) j["jitter"]["rho2"] = p.jitter_rho2;
  if (p.jitter_white_share != 0) j["jitter"]["white_share"] = p.jitter_white_share;
  if (p.jitter_parent_correlation != 0) j["jitter"]["parent_correlation"] = p.jitter_parent_correlation;
  j["bone_length_sigma"] = p.bone_length_sigma;
  return j;
}

void read_noise_params(ConfigNode& n, NoiseParams& p) {
  ConfigNode o = n.child("occlusion");
  p.occlusion_prob = o.number("prob", p.occlusion_prob, "probability that a pose has occluded joints", 0, 1);
  p.occluded_min = static_cast<int>(o.integer("min_joints", p.occluded_min, "fewest occluded joints in such a pose", 0, 16));
  p.occluded_max = static_cast<int>(o.integer("max_joints", p.occluded_max, "most occluded joints in such a pose", 0, 16));
  if (p.occluded_max < p.occluded_min) o.fail("max_joints", "expected max_joints >= min_joints");
  o.finish();
  ConfigNode d = n.child("displacement");
  p.displacement_prob = d.number("prob", p.displacement_prob, "per-joint probability of a displacement", 0, 1);
  p.sigma = d.number("sigma", p.sigma, "std of the position displacement, normalised feature units", 0, 10);
  p.sigma_rot_rad =
      d.number("sigma_rot_deg", p.sigma_rot_rad * 180 / M_PI, "std of a random rotation per displaced joint, degrees", 0, 180) * M_PI / 180;
  d.finish();
  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    n.fail("", e.what());
  }
}

nlohmann::json noise_params_to_json(const NoiseParams& p) {
  return {{"occlusion", {{"prob", p.occlusion_prob}, {"min_joints", p.occluded_min}, {"max_joints", p.occluded_max}}},
          {"displacement", {{"prob", p.displacement_prob}, {"sigma", p.sigma}, {"sigma_rot_deg", p.sigma_rot_rad * 180 / M_PI}}}};
}

SensorNoiseParams read_sensor_noise_file(const std::string& path) {
  const nlohmann::json j = read_json_file(path);
  return sensor_noise_from_json(&j, path);
}

}  // namespace posemend
