// posemend inspect: how often real sensor skeletons have occluded joints (the paper's Figure 3),
// for one MSR Action3D file, one Kinect17 CSV, or a folder of them.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <unistd.h>
#include <vector>

#include "cli/commands.h"
#include "cli/config_dir.h"
#include "cli/motion_options.h"
#include "infer/sensor_json.h"
#include "mocap/limits.h"
#include "core/error.h"
#include "mocap/msr.h"
#include "mocap/pose_csv.h"
#include "core/text.h"
#include "train/occlusion_stats.h"

namespace posemend::cli {

namespace {

constexpr const char* kInspectHelp =
    "usage: posemend inspect FILE|DIR [--json OUT] [options]\n"
    "\n"
    "Counts occluded Kinect17 joints per frame in real sensor skeletons: MSR Action3D files\n"
    "(*_skeleton3D.txt; any other non-.csv file is read as MSR too) or the paper's Kinect17 CSV\n"
    "(*.csv, confidence 0 = occluded). A folder is read non-recursively (its *_skeleton3D.txt and\n"
    "*.csv files). Prints the histogram of frames with 0, 1, 2, ... occluded joints, the share of\n"
    "frames with at least one, and per-joint occlusion rates, all over frames with a skeleton;\n"
    "frames without one (MSR: c = 0 on all 20 lines; CSV: all 17 joints occluded) are counted apart.\n"
    "A file that cannot be read is reported and the others are still counted, but the exit status\n"
    "is then 1 and no --json is written. Any other recording (sensor point rows with --layout, OpenPose\n"
    "JSON, Azure Kinect JSON; see posemend denoise --help) is one FILE, or a folder of OpenPose frames\n"
    "with --input-format openpose-json; frames without a body are counted apart.\n"
    "\n"
    "options:\n"
    "  --json OUT        also write the figures as JSON (atomically)\n"
    "  --mapping FILE    MSR skeleton mapping (default: configs/skeletons/msr_action3d.tsv)\n"
    "  --fps F           MSR frame rate (default 15; the files do not say)\n"
    "  --layout NAME     the layout of sensor point rows (configs/skeletons/NAME.tsv)\n"
    "  --input-format F  the format of FILE (default: told from the content)\n"
    "  --verbose         one line per file\n";


void print_report(const std::string& input, const OcclusionStats& st, long failed) {
  std::fputs(occlusion_stats_report(input, st, failed).c_str(), stdout);
}

bool is_csv(const std::filesystem::path& p) { return p.extension() == ".csv"; }

// A recording in one of the other sensor formats (told from --layout, --input-format or the
// content of a single file): read whole with load_any_motion. Returns -1 when `input` is for the
// MSR/CSV path below.
int inspect_sensor_recording(const Args& a, const std::string& input, const std::string& json_out) {
  MotionSourceOptions o = motion_options(a);
  if (!o.format && o.layout.empty()) {
    if (std::filesystem::is_directory(input) || !std::filesystem::exists(input)) return -1;
    o.format = detect_motion_format({input}, o);
    if (*o.format == MotionFormat::kMsr || *o.format == MotionFormat::kCsv) return -1;
  }
  if (a.has("--fps")) o.sensor_fps = a.fps(15.0);
  const LoadedMotion m = load_any_motion({input}, o);
  for (const auto& w : m.warnings) std::fprintf(stderr, "%s\n", w.c_str());
  OcclusionStats st;
  st.add(m.sequence, nullptr);
  st.sensor_files = 1;
  print_report(input, st, 0);
  if (!json_out.empty()) {
    write_file_atomically(json_out, occlusion_stats_json(input, st));
    std::printf("written          %s\n", json_out.c_str());
  }
  return 0;
}

}  // namespace

int run_inspect(int argc, char** argv) {
  const Args a(argc, argv, {"--json", "--mapping", "--fps", "--layout", "--input-format"}, {"--verbose"});
  if (a.help()) {
    std::fputs(kInspectHelp, stdout);
    return 0;
  }
  if (a.positional().size() != 1) throw UsageError("expected one FILE or DIR to inspect");
  const double fps = a.fps(15.0);
  const std::string input = a.positional().front();
  const std::string json_out = a.get("--json");
  const bool verbose = a.has("--verbose");

  if (const int status = inspect_sensor_recording(a, input, json_out); status >= 0) return status;
  std::error_code ec;
  const bool is_dir = std::filesystem::is_directory(input, ec);
  std::vector<std::string> files;
  if (is_dir) {
    for (const auto& e : std::filesystem::directory_iterator(input, ec)) {
      if (!e.is_regular_file()) continue;
      const std::string p = e.path().string();
      if (is_msr_file_name(p) || is_csv(e.path())) files.push_back(p);
    }
    if (ec) throw InputError({input, 0, 0}, "cannot list the folder: " + ec.message());
    std::sort(files.begin(), files.end());
    if (files.empty())
      throw InputError({input, 0, 0}, "no MSR skeleton files (*_skeleton3D.txt) or Kinect17 CSVs (*.csv) in this folder");
  } else {
    if (!std::filesystem::exists(input, ec)) throw InputError({input, 0, 0}, "no such file or folder");
    files.push_back(input);
  }

  // The mapping is read (once, and a bad one is fatal) only when there are MSR files.
  MsrMapping mapping;
  if (std::any_of(files.begin(), files.end(), [](const std::string& f) { return !is_csv(f); }))
    mapping = read_msr_mapping(a.get("--mapping", config_dir() + "/skeletons/msr_action3d.tsv"));

  OcclusionStats st;
  long failed = 0;
  const bool tty = ::isatty(2) != 0;
  for (std::size_t i = 0; i < files.size(); ++i) {
    const std::string& file = files[i];
    const long frames_before = st.frames, no_skel_before = st.no_skeleton, clean_before = st.histogram[0];
    try {
      if (is_csv(file)) {
        const PoseCsv csv = read_pose_csv(file);
        st.add(csv.sequence, nullptr);
        ++st.csv_files;
      } else {
        const MsrRecording rec = read_msr(file, mapping, fps);
        st.add(rec.sequence, &rec.no_skeleton);
        ++st.msr_files;
      }
      if (verbose)
        std::printf("%s: %ld frames, %ld without a skeleton, %ld with occlusions\n", file.c_str(), st.frames - frames_before,
                    st.no_skeleton - no_skel_before,
                    (st.frames - frames_before) - (st.no_skeleton - no_skel_before) - (st.histogram[0] - clean_before));
    } catch (const InputError& e) {
      if (!is_dir) throw;
      if (tty) std::fprintf(stderr, "\n");
      std::fprintf(stderr, "%s\n", e.what());
      ++failed;
    }
    if (is_dir && !verbose) {
      if (tty) std::fprintf(stderr, "\rinspect: %zu/%zu files", i + 1, files.size());
      else if ((i + 1) % 50 == 0 || i + 1 == files.size()) std::fprintf(stderr, "inspect: %zu/%zu files\n", i + 1, files.size());
    }
  }
  if (is_dir && tty && !verbose) std::fprintf(stderr, "\n");

  print_report(input, st, failed);
  if (failed > 0) {
    std::fprintf(stderr, "inspect: %ld of %zu files could not be read%s\n", failed, files.size(),
                 json_out.empty() ? "" : "; no JSON written");
    return 1;
  }
  if (!json_out.empty()) {
    write_file_atomically(json_out, occlusion_stats_json(input, st));
    std::printf("written          %s\n", json_out.c_str());
  }
  return 0;
}

}  // namespace posemend::cli
