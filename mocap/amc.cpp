#include "mocap/amc.h"

#include <numbers>
#include <cmath>

#include "core/text.h"
#include "mocap/fast_sincos.h"
#include "mocap/limits.h"

namespace posemend {

namespace {

// Open-addressed lookup of segment names that are predicted from the previous frame: AMC
// writers emit bones in the same order every frame, so the common case is one comparison.
struct BoneLookup {
  const AsfSkeleton& sk;
  std::vector<int> order;  // segment index seen at each line position in the previous frame
  explicit BoneLookup(const AsfSkeleton& s) : sk(s) {}
  int find(std::string_view name, std::size_t position) {
    if (position < order.size()) {
      const int guess = order[position];
      if (sk.names[static_cast<std::size_t>(guess)] == name) return guess;
    }
    const auto it = sk.index.find(std::string(name));
    const int found = it == sk.index.end() ? -1 : it->second;
    if (found >= 0) {
      if (position < order.size()) order[position] = found;
      else order.push_back(found);
    }
    return found;
  }
};

// The header: keywords, one a line (:FULLY-SPECIFIED, :DEGREES, :RADIANS), before the first
// frame. Returns whether angles are in degrees (`degrees`, the skeleton's, unless a keyword says).
bool read_header(TextScanner& s, bool degrees) {
  s.skip_empty_lines('#');
  if (s.at_end()) s.fail_here("empty file, expected an AMC motion (:FULLY-SPECIFIED, :DEGREES, then numbered frames)");
  while (!s.at_end() && s.peek() == ':') {
    const Token kw = s.token();
    if (kw.text == ":FULLY-SPECIFIED") {
    } else if (kw.text == ":DEGREES") {
      degrees = true;
    } else if (kw.text == ":RADIANS") {
      degrees = false;
    } else {
      s.fail(kw, "unknown keyword '" + std::string(kw.text) + "', expected :FULLY-SPECIFIED, :DEGREES or :RADIANS");
    }
    s.next_line();
    s.skip_empty_lines('#');
  }
  return degrees;
}

// A file that ends inside its last frame (numbered `frame_number`, at least the second): the
// bones the frame lacks take the previous frame's values, with a warning naming them and `line`.
void complete_last_frame(AmcMotion& m, const AsfSkeleton& skeleton, const std::vector<int>& needed, const std::vector<int>& seen_in_frame,
                         int line, int frame_number) {
  std::string missing;
  const std::size_t cc = static_cast<std::size_t>(m.channel_count);
  double* last = m.values.data() + static_cast<std::size_t>(m.frames - 1) * cc;
  const double* previous = last - cc;  // (not last[i - cc] with an unsigned i < cc: that wraps)
  for (int seg : needed) {
    const auto si = static_cast<std::size_t>(seg);
    if (seen_in_frame[si] == m.frames - 1) continue;
    missing += (missing.empty() ? "'" : ", '") + skeleton.names[si] + "'";
    const auto off = static_cast<std::size_t>(skeleton.channel_offset[si]);
    for (std::size_t k = 0; k < skeleton.dof[si].size(); ++k) last[off + k] = previous[off + k];
  }
  if (!missing.empty())
    m.warnings.push_back(m.file + ":" + std::to_string(line) + ": warning: the file ends inside frame " + std::to_string(frame_number) +
                         " (missing " + missing + "), completed from frame " + std::to_string(frame_number - 1));
}

}  // namespace

AmcMotion parse_amc(std::string_view text, const std::string& file_name, const AsfSkeleton& skeleton,
                    const AmcOptions& options) {
  TextScanner s(text, file_name);
  AmcMotion m;
  m.file = file_name;
  m.channel_count = skeleton.channel_count;
  bool degrees = skeleton.degrees;

  degrees = read_header(s, degrees);
  const double to_rad = degrees ? std::numbers::pi / 180.0 : 1.0;
  // Plausibility limits in the file's own units (mocap/limits.h).
  const double angle_limit = degrees ? limits::kMaxAngleDeg : limits::kMaxAngleDeg * std::numbers::pi / 180.0;
  const double position_limit = limits::kMaxPositionM / skeleton.metres_per_unit;
  auto implausible = [&](const std::string& bone, std::size_t k, double x, bool angle) {
    const std::string what = "bone '" + bone + "' value " + std::to_string(k + 1) + ": " + (angle ? "angle" : "position");
    throw InputError(s.last_number_location(),
                     angle ? limits::implausible(what, x, angle_limit, degrees ? "degrees" : "radians")
                           : limits::implausible(what, x, position_limit,
                                                 "units (" + limits::number(limits::kMaxPositionM) + " m)"));
  };

  // Segments that carry values; each must appear once in every frame.
  std::vector<int> needed;
  for (int i = 0; i < skeleton.segment_count(); ++i)
    if (!skeleton.dof[static_cast<std::size_t>(i)].empty()) needed.push_back(i);
  std::vector<int> seen_in_frame(static_cast<std::size_t>(skeleton.segment_count()), -1);
  BoneLookup lookup(skeleton);
  m.values.reserve(text.size() / 8);

  int expected_number = -1;
  Token frame_token;
  auto finish_frame = [&](const Token& at_next) {
    for (int seg : needed)
      if (seen_in_frame[static_cast<std::size_t>(seg)] != m.frames - 1)
        s.fail(at_next, "frame " + std::to_string(expected_number - 1) + " (line " + std::to_string(frame_token.line) +
                            ") is missing bone '" + skeleton.names[static_cast<std::size_t>(seg)] +
                            "', expected one line for every bone with dof");
  };

  std::size_t line_in_frame = 0;
  while (true) {
    s.skip_empty_lines('#');
    if (s.at_end()) break;
    const Token first = s.token();
    const char c0 = first.text[0];
    if (c0 >= '0' && c0 <= '9') {
      const long long number = s.to_int(first, "frame number");
      if (number > limits::kMaxAmcFrameNumber)
        s.fail(first, "frame number " + std::to_string(number) + " is beyond " + std::to_string(limits::kMaxAmcFrameNumber) +
                          ", expected a frame number in 0 .. " + std::to_string(limits::kMaxAmcFrameNumber));
      if (m.frames > 0) finish_frame(first);
      if (expected_number >= 0 && number != expected_number)
        s.fail(first, "frame " + std::to_string(number) + " follows frame " + std::to_string(expected_number - 1) +
                          ", expected frame " + std::to_string(expected_number) + " (frames must be consecutive)");
      if (m.frames == 0) m.first_frame = static_cast<int>(number);
      expected_number = static_cast<int>(number) + 1;
      frame_token = first;
      ++m.frames;
      m.values.resize(m.values.size() + static_cast<std::size_t>(m.channel_count), 0.0);
      line_in_frame = 0;
      if (!s.at_line_end()) {
        const Token extra = s.token();
        s.fail(extra, "unexpected '" + std::string(extra.text) + "' after the frame number, expected a new line");
      }
      s.next_line();
      continue;
    }
    if (m.frames == 0) s.fail(first, "bone line '" + std::string(first.text) + "' before the first frame number, expected a frame number");
    const int seg = lookup.find(first.text, line_in_frame++);
    if (seg < 0) s.fail(first, "unknown bone '" + std::string(first.text) + "', expected a bone of " + skeleton.file);
    const auto& dofs = skeleton.dof[static_cast<std::size_t>(seg)];
    if (dofs.empty()) s.fail(first, "bone '" + std::string(first.text) + "' has no dof in the skeleton, expected no line for it");
    if (seen_in_frame[static_cast<std::size_t>(seg)] == m.frames - 1)
      s.fail(first, "bone '" + std::string(first.text) + "' appears twice in frame " + std::to_string(expected_number - 1));
    seen_in_frame[static_cast<std::size_t>(seg)] = m.frames - 1;
    double* out = m.values.data() + static_cast<std::size_t>(m.frames - 1) * static_cast<std::size_t>(m.channel_count) +
                  skeleton.channel_offset[static_cast<std::size_t>(seg)];
    std::size_t k = 0;
    double x = 0;
    while (true) {
      if (k == dofs.size()) {
        if (!s.at_line_end()) {
          const Token extra = s.token();
          s.fail(extra, "bone '" + std::string(first.text) + "' has more than " + std::to_string(dofs.size()) +
                            " values, its dof needs " + std::to_string(dofs.size()));
        }
        break;
      }
      const TextScanner::Scan r = s.next_double(x);
      if (r == TextScanner::Scan::kEnd) break;
      if (r == TextScanner::Scan::kBad) s.to_double(s.token(), "bone '" + std::string(first.text) + "' value " + std::to_string(k + 1));
      const bool angle = dofs[k] >= Dof::kRx;
      if (std::abs(x) > (angle ? angle_limit : position_limit)) implausible(std::string(first.text), k, x, angle);
      out[k] = angle ? x * to_rad : x;
      ++k;
    }
    if (k != dofs.size())
      s.fail(first, "bone '" + std::string(first.text) + "' has " + std::to_string(k) + " value" + (k == 1 ? "" : "s") +
                        ", its dof needs " + std::to_string(dofs.size()));
    s.next_line();
  }
  if (m.frames == 0) s.fail_here("no frames, expected numbered frames after the header");
  const Token at_end{{}, s.line(), s.column()};
  if (options.strict || m.frames < 2) {
    finish_frame(at_end);
    return m;
  }
  complete_last_frame(m, skeleton, needed, seen_in_frame, at_end.line, expected_number - 1);
  return m;
}

AmcMotion read_amc(const std::string& path, const AsfSkeleton& skeleton, const AmcOptions& options) {
  const std::string text = read_text_file(path);
  return parse_amc(text, path, skeleton, options);
}

namespace {

// Per-frame scratch: the sine and cosine of every half angle of a frame, computed in one
// vectorised pass (mocap/fast_sincos.h).
struct HalfAngles {
  std::vector<double> half, s, c;
};

// Quaternion products are cheaper than 3x3 matrix products and give the output rotation
// directly. The dof rotations compose so that the first listed dof is applied first:
// R = R_last * ... * R_first, i.e. q_R = q_last * ... * q_first.
void pose_frame(const AsfSkeleton& sk, const std::vector<Quat>& axis_q, const double* values, Vec3* start, Vec3* end,
                Quat* rot, HalfAngles& h) {
  const int n = sk.segment_count();
  const auto channels = static_cast<std::size_t>(sk.channel_count);
  h.half.resize(channels);
  h.s.resize(channels);
  h.c.resize(channels);
  for (std::size_t k = 0; k < channels; ++k) h.half[k] = values == nullptr ? 0.0 : 0.5 * values[k];
  sincos_many(h.half.data(), h.s.data(), h.c.data(), channels);
  auto axis_quat_at = [&](int axis, std::size_t channel) {
    const double sv = h.s[channel];
    return Quat(h.c[channel], axis == 0 ? sv : 0.0, axis == 1 ? sv : 0.0, axis == 2 ? sv : 0.0);
  };
  // Root: translation and rotation in the :root order.
  Vec3 t = sk.root_position_m;
  Quat r = Quat::Identity();
  const auto& root_dof = sk.dof[0];
  for (std::size_t k = 0; k < root_dof.size(); ++k) {
    const Dof d = root_dof[k];
    const double v = values == nullptr ? 0.0 : values[k];
    if (d <= Dof::kTz) t[static_cast<int>(d)] += v * sk.metres_per_unit;
    else r = axis_quat_at(static_cast<int>(d) - 3, k) * r;
  }
  rot[0] = (axis_q[0] * r * axis_q[0].conjugate()).normalized();
  start[0] = t;
  end[0] = t;
  for (int i = 1; i < n; ++i) {
    const auto si = static_cast<std::size_t>(i);
    const auto p = static_cast<std::size_t>(sk.parent[si]);
    Quat local = Quat::Identity();
    const auto& dofs = sk.dof[si];
    if (values != nullptr) {
      const auto off = static_cast<std::size_t>(sk.channel_offset[si]);
      for (std::size_t k = 0; k < dofs.size(); ++k) local = axis_quat_at(static_cast<int>(dofs[k]) - 3, off + k) * local;
    }
    const Quat g = sk.axis_is_identity[si] ? Quat(rot[p] * local) : Quat(rot[p] * (axis_q[si] * local * axis_q[si].conjugate()));
    rot[si] = g;
    start[si] = end[p];
    end[si] = start[si] + g._transformVector(sk.offset_m[si]);
  }
}

}  // namespace

SegmentTrack amc_forward_kinematics(const AsfSkeleton& sk, const AmcMotion& motion, double fps) {
  POSEMEND_CHECK(motion.channel_count == sk.channel_count, "motion read for another skeleton");
  SegmentTrack tr;
  tr.source = motion.file;
  tr.names = sk.names;
  tr.parent = sk.parent;
  tr.fps = fps;
  tr.frames = motion.frames;
  const auto n = static_cast<std::size_t>(sk.segment_count());
  std::vector<Quat> axis_q(n);
  for (std::size_t i = 0; i < n; ++i) axis_q[i] = Quat(sk.axis[i]).normalized();
  tr.rest_start_m.resize(n);
  tr.rest_end_m.resize(n);
  tr.rest_rotation.resize(n);
  HalfAngles scratch;
  pose_frame(sk, axis_q, nullptr, tr.rest_start_m.data(), tr.rest_end_m.data(), tr.rest_rotation.data(), scratch);
  const std::size_t total = n * static_cast<std::size_t>(motion.frames);
  tr.start_m.resize(total);
  tr.end_m.resize(total);
  tr.rotation.resize(total);
  for (int f = 0; f < motion.frames; ++f) {
    const std::size_t base = static_cast<std::size_t>(f) * n;
    pose_frame(sk, axis_q, motion.values.data() + static_cast<std::size_t>(f) * static_cast<std::size_t>(motion.channel_count),
               tr.start_m.data() + base, tr.end_m.data() + base, tr.rotation.data() + base, scratch);
  }
  return tr;
}

}  // namespace posemend
