// posemend stream: live, strictly causal denoising (infer/denoiser.h StreamDenoiser) of one frame
// per line on stdin to one frame per line on stdout, with per-frame latency percentiles at EOF.
#include <algorithm>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/config_dir.h"
#include "cli/filter_options.h"
#include "cli/model_option.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "infer/denoiser.h"
#include "infer/pose_json.h"
#include "infer/stream_bodies.h"
#include "mocap/geometry.h"
#include "mocap/limits.h"
#include "mocap/motion_source.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"

namespace posemend::cli {

namespace {

// std::getline with a bound: reads one line of at most limits::kMaxStreamLineBytes into `line`
// through `buffer` (allocated once by the caller); a longer one is consumed to its end without
// being kept, and `too_long` says so. False at the end of the input. istream::getline scans the
// stream's buffer in bulk: this is on every frame's path.
bool read_bounded_line(std::istream& in, std::vector<char>& buffer, std::string& line, bool& too_long) {
  buffer.resize(limits::kMaxStreamLineBytes + 1);
  too_long = false;
  in.getline(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  const auto extracted = static_cast<std::size_t>(in.gcount());
  if (in.fail() && !in.eof()) {  // the buffer filled before the line ended
    in.clear();
    in.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
    too_long = true;
    line.clear();
    return true;
  }
  if (extracted == 0 && in.eof()) return false;
  // The newline, when there was one, was extracted but not stored.
  line.assign(buffer.data(), in.eof() ? extracted : extracted - 1);
  return true;
}

constexpr const char* kStreamHelp =
    "usage: posemend stream [--model MODEL.h5|MODEL.pmd] [options] < FRAMES > DENOISED\n"
    "\n"
    "Denoises a live stream, frame by frame and strictly causally: the bone-length scale is the running\n"
    "median of the frames seen so far and the filter looks at past frames only. One frame per input line,\n"
    "one denoised frame per output line in the same format, flushed at once. Joints in Kinect17 order:\n"
    "  waist torso collar neck head left_shoulder left_elbow left_wrist right_shoulder right_elbow\n"
    "  right_wrist left_hip left_knee left_ankle right_hip right_knee right_ankle\n"
    "Positions in metres, rotations the global unit quaternions (x, y, z, w) of the Kinect17 convention,\n"
    "confidence in [0, 1] (0 = occluded / not tracked).\n"
    "\n"
    "  csv:  136 comma-separated numbers: for each joint x,y,z,qx,qy,qz,qw,confidence\n"
    "        (all 17 quaternions 0,0,0,0 = positions only: rotations are derived from the positions)\n"
    "  json: {\"joints\": [[x,y,z,qx,qy,qz,qw,confidence], ... 17]}\n"
    "        or positions only {\"joints\": [[x,y,z,confidence], ... 17]}\n"
    "Output lines always carry rotations, and confidence 1 (every joint is the model's estimate).\n"
    "\n"
    "More than one body: a line may carry the sensor's body id, an integer in [0, 4294967295] (Nuitrack's\n"
    "user id, Azure Kinect's body id): csv and --layout lines a leading field body=N, json a key \"body\": N.\n"
    "A line without one is body 0. Each body has its own state (scale, window, filter), and its output\n"
    "line carries its id back. A frame with no joint tracked restarts that body's window only. A body\n"
    "with no frame among the last --body-timeout frames (of all bodies) is dropped and its state freed\n"
    "(a note on stderr); a new body while --max-bodies are live is refused (an error, no output line).\n"
    "\n"
    "Blank lines and lines starting with '#' are skipped. A malformed line gets one error on stderr\n"
    "(stdin:LINE:COL: error: ...) and no output line; the stream goes on. A frame is refused unless every\n"
    "number is finite, every joint lies within 1000 m of the origin and every non-zero quaternion has a\n"
    "norm within 0.1 of 1. At end of input, stderr gets\n"
    "the per-frame latency (encode + network + filter + decode) percentiles p50, p99 and max in\n"
    "microseconds. Exit status 0, or 1 when some line was rejected.\n"
    "\n"
    "options:\n";
// After --model (cli/model_option.h).
constexpr const char* kStreamHelpOptions =
    "  --input-format F      csv (default) | json\n"
    "  --layout NAME         input lines are one frame of a sensor layout's points instead (x y z [confidence]\n"
    "                        per point, comma- or blank-separated, the layout's order and units:\n"
    "                        configs/skeletons/NAME.tsv, e.g. kinect-v2, azure-kinect, mediapipe-pose); output\n"
    "                        lines are Kinect17 CSV in the sensor's camera frame (--convention: the internal one)\n"
    "  --mapping FILE        the same with a point mapping file\n"
    "  --max-bodies N        bodies live at once, 1 .. 1024 (default 16)\n"
    "  --body-timeout N      frames of the stream (every body's) after which a body without one is\n"
    "                        dropped; 0 = never (default 300)\n"
    "  --filter F            none | sg-causal (causal Savitzky-Golay) | one-euro (default: the model's own\n"
    "                        filter, e.g. the default model's One Euro; sg-causal for a model without\n"
    "                        one); without --filter the options below adjust the model's own\n"
    ;
// After the filter options (filter_options.h prints them with their defaults).
constexpr const char* kStreamHelpTail =
    "  --fps F               the rate the frames arrive at, for One Euro's cutoffs (default: the model's)\n"
    "  --convention C        native (default) | unity (x mirrored), of input and output alike (with --layout:\n"
    "                        of the output only)\n"
    "  --precision P         fp32 (default) | fp16 | bf16 | int8 | w8a8: the network's weights for live use; fp16\n"
    "                        reads half the bytes per frame (about 3x faster on the paper's network) for\n"
    "                        ~1e-3 output difference; int8 (one scale per output row) a quarter, for a\n"
    "                        larger difference; w8a8: int8 weights and activations, integer products\n"
    "                        (AVX512-VNNI, else AVX2), the fastest (README \"Measured\")\n";

double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0;
  const auto i = static_cast<std::size_t>(std::min<double>(static_cast<double>(sorted.size() - 1),
                                                           std::ceil(p / 100.0 * static_cast<double>(sorted.size())) - 1));
  return sorted[i];
}

// How lines come in and frames go out: the line format (CSV, JSON, or a sensor layout's points)
// and the frame of the output.
struct StreamFormat {
  bool json = false;
  std::optional<PointMapping> points;  // --layout: sensor points in, Kinect17 out in the sensor's frame
  bool sensor_frame = false;           // output back in the sensor's camera frame
  bool unity = false;                  // --convention unity: mirrored in and out
};

// The line formats of --input-format (default CSV; sensor points come with --layout instead).
enum class StreamLineFormat { kCsv, kJson };
constexpr EnumNames<StreamLineFormat, 2> kStreamLineFormatNames{"format", {"csv", "json"}};

StreamFormat stream_format_from_args(const Args& a) {
  StreamFormat f;
  try {
    if (a.has("--input-format")) f.json = kStreamLineFormatNames.parse(a.get("--input-format")) == StreamLineFormat::kJson;
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--input-format: ") + e.what());
  }
  if (a.has("--layout") || a.has("--mapping")) {
    if (a.has("--input-format")) throw UsageError("--layout gives the input lines' format; give it without --input-format");
    MotionSourceOptions o;
    o.mapping_dir = config_dir() + "/skeletons";
    o.mapping_file = a.get("--mapping");
    f.points = read_layout_mapping(a.get("--layout"), o);
  }
  f.sensor_frame = f.points && !a.has("--convention");
  try {
    f.unity = a.has("--convention") && parse_convention(a.get("--convention")) == Convention::kUnity;
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--convention: ") + e.what());
  }
  return f;
}

// The model for a live stream: one that looks ahead runs offline only.
Denoiser load_stream_model(const Args& a) {
  const std::string model_path = model_path_from_args(a, "stream");
  Denoiser denoiser = Denoiser::load(model_path, precision_from_args(a));
  if (denoiser.formulation().lookahead > 0)
    throw InputError({model_path, 0, 0}, "the model looks " + std::to_string(denoiser.formulation().lookahead) +
                                             " frames ahead (formulation " + denoiser.formulation().describe() +
                                             "): it runs offline only (posemend denoise), not in a live stream");
  return denoiser;
}

void mirror_frame(StreamFrame& f) {
  for (int j = 0; j < kJointCount; ++j) {
    f.position_m[idx(j)] = mirror_x(f.position_m[idx(j)]);
    f.rotation[idx(j)] = mirror_x(f.rotation[idx(j)]);
  }
}

// The loop's state: one line in, at most one frame out, timings and refusals counted.
class StreamLoop {
 public:
  StreamLoop(const Denoiser& denoiser, const StreamFormat& format, StreamBodies& bodies)
      : format_(format), bodies_(bodies) {
    one_.fps = denoiser.fps();
    one_.resize(1);
    out_.confidence.fill(1.0f);
    latency_us_.reserve(1 << 16);
    io_us_.reserve(1 << 16);
  }

  // One error line per refused line, counted for the exit status.
  void refuse(const SourceLocation& where, const std::string& what) {
    std::fprintf(stderr, "%s\n", format_error(where, what).c_str());
    std::fflush(stderr);
    ++rejected_;
  }

  // One input line; false when standard output cannot be written (the stream ends).
  bool line(const std::string& line, long line_number) {
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') return true;
    const SourceLocation where{"stdin", static_cast<int>(line_number), 0};
    const auto t_parse = Clock::now();
    StreamFrame in;
    try {
      in = format_.points ? parse_stream_points_line(line, {"stdin", static_cast<int>(line_number), 0}, *format_.points)
                          : format_.json ? parse_stream_json_line(line, where) : parse_stream_csv_line(line, where);
    } catch (const InputError& e) {
      refuse(e.where(), e.message());
      return true;
    }
    if (format_.unity && !format_.points) mirror_frame(in);  // sensor points are in the sensor's frame, which the mapping turns
    if (!in.has_rotations) {  // rotations_from_positions works on sequences
      std::copy(in.position_m.begin(), in.position_m.end(), one_.position_m.begin());
      std::copy(in.confidence.begin(), in.confidence.end(), one_.confidence.begin());
      rotations_from_positions(one_);
      std::copy(one_.rotation.begin(), one_.rotation.end(), in.rotation.begin());
    }
    const auto t0 = Clock::now();
    StreamPushResult pushed = StreamPushResult::kOk;
    try {
      pushed = bodies_.push(in.body.value_or(0), in.position_m.data(), in.rotation.data(), in.confidence.data(),
                            out_.position_m.data(), out_.rotation.data());
    } catch (const StreamBodyLimitError& e) {
      note_expired(line_number);
      refuse(where, std::string(e.what()) + " (--max-bodies, --body-timeout)");
      return true;
    } catch (const std::invalid_argument& e) {  // the parsers refuse these first; kept as a safety net
      note_expired(line_number);
      refuse(where, e.what());
      return true;
    }
    const auto t1 = Clock::now();
    note_expired(line_number);
    if (in.body) bodies_seen_ = true;
    out_.body = in.body;
    if (pushed == StreamPushResult::kDropped) {
      refuse(where, "the frame encodes to non-finite features (a skeleton too small for the running bone-length scale, "
                    "or a model that overflows); no output for it, the stream's state is kept");
      return true;
    }
    if (pushed == StreamPushResult::kFilterReset) {
      std::fprintf(stderr, "stdin:%ld: warning: the filter's state overflowed on this frame; the filter was restarted\n", line_number);
      std::fflush(stderr);
    }
    if (!write_frame()) return false;
    const auto t2 = Clock::now();
    latency_us_.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    io_us_.push_back(std::chrono::duration<double, std::micro>((t0 - t_parse) + (t2 - t1)).count());
    return true;
  }

  // The summary on stderr; the exit status (1 when a line was refused).
  int finish() {
    const std::size_t frames = latency_us_.size();
    std::sort(latency_us_.begin(), latency_us_.end());
    std::sort(io_us_.begin(), io_us_.end());
    if (bodies_seen_)
      std::fprintf(stderr, "stream: %ld body(ies) dropped after --body-timeout, %d live at the end\n", dropped_bodies_, bodies_.live());
    if (frames == 0) {
      std::fprintf(stderr, "stream: 0 frames, %ld line(s) rejected; no latency to report\n", rejected_);
    } else {
      std::fprintf(stderr,
                   "stream: %zu frames, %ld line(s) rejected\n"
                   "latency per frame (encode + network + filter + decode): p50 %.1f us, p99 %.1f us, max %.1f us\n"
                   "line parse (+ rotations from positions) + format + write: p50 %.1f us, p99 %.1f us, max %.1f us\n",
                   frames, rejected_, percentile(latency_us_, 50), percentile(latency_us_, 99), latency_us_.back(),
                   percentile(io_us_, 50), percentile(io_us_, 99), io_us_.back());
    }
    return rejected_ > 0 ? 1 : 0;
  }

 private:
  using Clock = std::chrono::steady_clock;

  // A note on stderr per body the timeout dropped at this line's frame.
  void note_expired(long line_number) {
    for (const std::uint32_t body : bodies_.take_expired()) {
      std::fprintf(stderr, "stdin:%ld: note: body %u had no frame among the last %lld; dropped, its state freed\n", line_number,
                   static_cast<unsigned>(body), static_cast<long long>(bodies_.limits().timeout_frames));
      ++dropped_bodies_;
    }
  }

  bool write_frame() {
    if (format_.unity) mirror_frame(out_);
    StreamFrame written = out_;
    if (format_.sensor_frame) stream_frame_to_camera(written, *format_.points);
    text_ = format_.json ? format_stream_json_line(written) : format_stream_csv_line(written);
    text_.push_back('\n');
    if (std::fwrite(text_.data(), 1, text_.size(), stdout) != text_.size() || std::fflush(stdout) != 0) {
      std::fprintf(stderr, "posemend stream: cannot write to standard output: %s\n", std::strerror(errno));
      return false;
    }
    return true;
  }

  const StreamFormat& format_;
  StreamBodies& bodies_;
  PoseSequence one_;  // positions-only input: rotations_from_positions works on sequences
  StreamFrame out_;
  std::string text_;
  std::vector<double> latency_us_, io_us_;
  long rejected_ = 0;
  long dropped_bodies_ = 0;
  bool bodies_seen_ = false;  // some line carried a body id
};

}  // namespace

int run_stream(int argc, char** argv) {
  const Args a(argc, argv,
               {"--model", "--input-format", "--filter", "--sg-window", "--sg-order", "--min-cutoff", "--beta", "--d-cutoff", "--apply", "--apply-threshold",
                "--convention", "--precision", "--fps", "--layout", "--mapping", "--max-bodies", "--body-timeout"},
               {});
  if (a.help()) {
    std::fputs(kStreamHelp, stdout);
    std::fputs(kModelOptionHelp, stdout);
    std::fputs(kStreamHelpOptions, stdout);
    std::fputs((savgol_options_help(24) + one_euro_options_help(24) + joint_policy_options_help(24)).c_str(), stdout);
    std::fputs(kStreamHelpTail, stdout);
    return 0;
  }
  if (!a.positional().empty()) throw UsageError("unexpected argument '" + a.positional().front() + "'; frames come on stdin");
  const StreamFormat format = stream_format_from_args(a);
  const JointPolicy policy = joint_policy_from_args(a);
  const double stream_fps = a.fps(0);  // 0: the model's own rate
  StreamBodyLimits limits;
  limits.max_bodies = static_cast<int>(a.get_int("--max-bodies", limits.max_bodies, 1, kMaxStreamBodies));
  limits.timeout_frames = a.get_int("--body-timeout", static_cast<long>(limits.timeout_frames), 0, std::numeric_limits<long>::max());
  const Denoiser denoiser = load_stream_model(a);
  // Without --filter: the model's own filter, else causal Savitzky-Golay.
  const FilterSettings filter = model_filter_from_args(a, {FilterSettings::Kind::kNone, FilterSettings::Kind::kSgCausal, FilterSettings::Kind::kOneEuro},
                                                       denoiser.formulation(), FilterSettings::Kind::kSgCausal);
  StreamBodies bodies(denoiser, filter, stream_fps, policy, limits);

  std::ios::sync_with_stdio(false);
  StreamLoop loop(denoiser, format, bodies);
  std::string line;
  long line_number = 0;
  bool too_long = false;
  std::vector<char> line_buffer;
  while (read_bounded_line(std::cin, line_buffer, line, too_long)) {
    ++line_number;
    if (too_long) {
      loop.refuse(SourceLocation{"stdin", static_cast<int>(line_number), 0},
                  "the line is longer than " + std::to_string(limits::kMaxStreamLineBytes) + " bytes; refused unread");
      continue;
    }
    if (!loop.line(line, line_number)) return 1;
  }
  return loop.finish();
}

}  // namespace posemend::cli
