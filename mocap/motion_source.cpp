#include "mocap/motion_source.h"

#include <algorithm>
#include <filesystem>

#include "mocap/amc.h"
#include "mocap/asf.h"
#include "mocap/bvh.h"
#include "mocap/error.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"

namespace posemend {

namespace {
std::string extension(const std::string& p) {
  std::string e = std::filesystem::path(p).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
std::string stem(const std::string& p) { return std::filesystem::path(p).stem().string(); }
}  // namespace

LoadedMotion load_motion(const std::vector<std::string>& paths, const MotionSourceOptions& options) {
  LoadedMotion out;
  if (paths.size() == 2 && extension(paths[0]) == ".asf" && extension(paths[1]) == ".amc") {
    const AsfSkeleton sk = AsfSkeleton::build(read_asf(paths[0]));
    const AmcMotion motion = read_amc(paths[1], sk, AmcOptions{options.strict});
    out.warnings = motion.warnings;
    SegmentTrack track = amc_forward_kinematics(sk, motion, options.amc_fps);
    track.source = paths[1];
    out.mapping = options.mapping_file.empty() ? options.mapping_dir + "/cmu_asf.tsv" : options.mapping_file;
    out.sequence = Retargeter(read_mapping(out.mapping), track).run(track, stem(paths[1]));
    out.format = "asf/amc";
    return out;
  }
  if (paths.size() == 1 && extension(paths[0]) == ".bvh") {
    const BvhFile bvh = read_bvh(paths[0], options.bvh_metres_per_unit);  // plausibility limits in metres
    SegmentTrack track = bvh_to_segments(bvh, options.bvh_metres_per_unit);
    track.source = paths[0];
    if (!options.mapping_file.empty()) {
      out.mapping = options.mapping_file;
    } else if (track.find("LeftUpLeg") >= 0) {
      out.mapping = options.mapping_dir + "/cmu_bvh_motionbuilder.tsv";
    } else if (track.find("LeftHip") >= 0 && track.find("Chest") >= 0) {
      out.mapping = options.mapping_dir + "/cmu_bvh_3dsmax.tsv";
    } else {
      throw InputError({paths[0], 0, 0},
                       "no mapping knows this BVH hierarchy (neither MotionBuilder-style 'LeftUpLeg' nor 3ds Max-style "
                       "'LeftHip'/'Chest'), expected --mapping FILE");
    }
    out.sequence = Retargeter(read_mapping(out.mapping), track).run(track, stem(paths[0]));
    out.format = "bvh";
    return out;
  }
  if (paths.size() == 1 && extension(paths[0]) == ".csv") {
    out.sequence = read_pose_csv(paths[0], Convention::kNative, options.csv_fps).sequence;
    out.sequence.name = stem(paths[0]);
    out.format = "csv";
    return out;
  }
  std::string list;
  for (const auto& p : paths) list += (list.empty() ? "" : " ") + p;
  throw InputError({paths.empty() ? std::string() : paths[0], 0, 0},
                   "cannot tell the format of '" + list + "', expected SKELETON.asf MOTION.amc, FILE.bvh or FILE.csv");
}

std::vector<CmuTrial> find_cmu_trials(const std::string& dir) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw InputError({dir, 0, 0}, "not a directory, expected a CMU folder (DIR/subjects/SS/SS.asf)");
  const fs::path base = fs::is_directory(fs::path(dir) / "subjects") ? fs::path(dir) / "subjects" : fs::path(dir);
  std::vector<fs::path> subjects;
  for (const auto& e : fs::directory_iterator(base))
    if (e.is_directory()) subjects.push_back(e.path());
  std::sort(subjects.begin(), subjects.end());
  std::vector<CmuTrial> out;
  for (const auto& d : subjects) {
    const std::string subject = d.filename().string();
    std::vector<fs::path> amcs;
    for (const auto& f : fs::directory_iterator(d))
      if (extension(f.path().string()) == ".amc") amcs.push_back(f.path());
    if (amcs.empty()) continue;
    std::sort(amcs.begin(), amcs.end());
    const fs::path asf = d / (subject + ".asf");
    if (!fs::exists(asf)) throw InputError({asf.string(), 0, 0}, "missing skeleton for the " + std::to_string(amcs.size()) + " motions in " + d.string());
    for (const auto& a : amcs) out.push_back({a.stem().string(), subject, asf.string(), a.string()});
  }
  if (out.empty()) throw InputError({dir, 0, 0}, "no CMU trials found, expected DIR/subjects/SS/SS.asf with SS_TT.amc beside it");
  return out;
}

}  // namespace posemend
