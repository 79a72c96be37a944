#include "mocap/bvh.h"

#include <numbers>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <unordered_map>

#include "core/error.h"
#include "core/text.h"
#include "mocap/limits.h"

namespace posemend {

namespace {

constexpr std::array<BvhChannel, 6> kAllChannels = {BvhChannel::Xposition, BvhChannel::Yposition,
                                                    BvhChannel::Zposition, BvhChannel::Xrotation,
                                                    BvhChannel::Yrotation, BvhChannel::Zrotation};

bool channel_from_name(std::string_view s, BvhChannel& out) {
  for (const BvhChannel c : kAllChannels) {
    if (iequals(s, bvh_channel_name(c))) {
      out = c;
      return true;
    }
  }
  return false;
}

std::string quoted(const Token& t) {
  return t.empty() ? std::string("the end of the line") : "'" + std::string(t.text) + "'";
}

// Hierarchy and motion parser. The hierarchy is read with an explicit stack of open blocks,
// so that a hostile nesting depth cannot overflow the call stack.
class BvhParser {
 public:
  BvhParser(std::string_view text, const std::string& file, double metres_per_unit)
      : text_size_(text.size()), metres_per_unit_(metres_per_unit), sc_(text, file) {}

  BvhFile run() {
    sc_.skip_empty_lines();
    if (sc_.at_end()) sc_.fail_here("empty file, expected a BVH file starting with HIERARCHY");
    const Token h = next();
    if (!iequals(h.text, "HIERARCHY")) sc_.fail(h, "expected HIERARCHY at the start of a BVH file, got " + quoted(h));
    const Token root = next();
    if (!iequals(root.text, "ROOT")) {
      sc_.fail(root, "expected ROOT after HIERARCHY, got " + (root.empty() ? std::string("the end of the file") : quoted(root)));
    }
    open_joint(root, -1);
    hierarchy();
    const Token m = next();
    if (m.empty()) sc_.fail(m, "the file ends after the hierarchy, expected MOTION");
    if (m.text == "}") sc_.fail(m, "unbalanced braces: '}' closes nothing, expected MOTION");
    if (iequals(m.text, "ROOT")) sc_.fail(m, "a second ROOT, expected MOTION (one skeleton per file)");
    if (!iequals(m.text, "MOTION")) sc_.fail(m, "unexpected " + quoted(m) + " after the hierarchy, expected MOTION");
    int channels = 0;
    for (BvhJoint& j : bvh_.joints) {
      j.channel_offset = channels;
      channels += static_cast<int>(j.channels.size());
    }
    motion(channels);
    return std::move(bvh_);
  }

 private:
  struct Block {
    int joint = 0;          // the joint, or the joint owning the End Site
    bool end_site = false;  // an End Site block
    int line = 0;           // where the block's keyword is
    bool has_offset = false;
    bool has_channels = false;
    bool has_children = false;  // a JOINT or End Site seen inside
  };

  // The next token, across blank lines; empty at the end of the input.
  Token next() {
    sc_.skip_empty_lines();
    return sc_.token();
  }

  std::string joint_label(const Block& b) const {
    const std::string& name = bvh_.joints[static_cast<std::size_t>(b.joint)].name;
    return b.end_site ? "End Site of joint '" + name + "'" : "joint '" + name + "'";
  }

  void expect_open_brace(const std::string& what) {
    const Token t = next();
    if (t.text != "{") sc_.fail(t, "expected '{' after " + what + ", got " + (t.empty() ? std::string("the end of the file") : quoted(t)));
  }

  void expect_line_end(const std::string& after) {
    if (!sc_.at_line_end()) {
      const Token t = sc_.token();
      sc_.fail(t, "unexpected " + quoted(t) + " after " + after + ", expected the end of the line");
    }
  }

  // At ROOT/JOINT: reads the name and '{', adds the joint and opens its block.
  void open_joint(const Token& keyword, int parent) {
    const std::string kw = iequals(keyword.text, "ROOT") ? "ROOT" : "JOINT";
    const Token name = sc_.token();
    if (name.empty() || name.text == "{" || name.text == "}") {
      sc_.fail(name, kw + " without a name, expected a joint name before '{'");
    }
    const std::string n(name.text);
    if (const auto it = first_line_.find(n); it != first_line_.end()) {
      sc_.fail(name, "duplicate joint name '" + n + "' (first at line " + std::to_string(it->second) +
                         "), expected unique names");
    }
    first_line_.emplace(n, name.line);
    BvhJoint j;
    j.name = n;
    j.parent = parent;
    bvh_.joints.push_back(std::move(j));
    expect_open_brace(kw + " " + n);
    Block b;
    b.joint = static_cast<int>(bvh_.joints.size()) - 1;
    b.line = keyword.line;
    stack_.push_back(b);
  }

  void read_offset(Block& b, const Token& kw) {
    if (b.has_offset) sc_.fail(kw, joint_label(b) + " has a second OFFSET, expected one");
    if (!b.end_site && b.has_children) {
      sc_.fail(kw, "OFFSET of " + joint_label(b) + " comes after its children, expected it before them");
    }
    BvhJoint& j = bvh_.joints[static_cast<std::size_t>(b.joint)];
    Vec3 v;
    static const char* const axes[3] = {" x", " y", " z"};
    // The root's OFFSET places the body; every other one is a bone.
    const bool root = !b.end_site && j.parent < 0;
    const double limit_m = root ? limits::kMaxPositionM : limits::kMaxBoneLengthM;
    for (int a = 0; a < 3; ++a) {
      const Token t = sc_.token();
      v[a] = sc_.to_double(t, "OFFSET of " + joint_label(b) + axes[a]);
      if (std::abs(v[a]) > limit_m / metres_per_unit_)
        sc_.fail(t, limits::implausible("OFFSET of " + joint_label(b) + axes[a], v[a], limit_m / metres_per_unit_,
                                        "units (" + limits::number(limit_m) + " m at " + limits::number(metres_per_unit_) +
                                            " m per unit)"));
    }
    expect_line_end("the three numbers of OFFSET");
    (b.end_site ? j.end_site_offset : j.offset) = v;
    b.has_offset = true;
  }

  void read_channels(Block& b, const Token& kw) {
    const std::string label = joint_label(b);
    if (b.end_site) sc_.fail(kw, label + " has CHANNELS, expected only an OFFSET (an End Site has no channels)");
    if (b.has_channels) sc_.fail(kw, label + " has a second CHANNELS, expected one");
    if (b.has_children) sc_.fail(kw, "CHANNELS of " + label + " come after its children, expected them before them");
    const Token count_tok = sc_.token();
    const long long count = sc_.to_int(count_tok, "CHANNELS count of " + label);
    if (count < 0 || count > 6) {
      sc_.fail(count_tok, "CHANNELS count " + std::to_string(count) + " of " + label + " is out of range, expected 0 to 6");
    }
    std::vector<BvhChannel> list;
    for (;;) {
      const Token t = sc_.token();
      if (t.empty()) {
        if (static_cast<long long>(list.size()) != count) {
          sc_.fail(t, "CHANNELS of " + label + " says " + std::to_string(count) + " but lists " +
                          std::to_string(list.size()) + " channel names, expected " + std::to_string(count) + " names");
        }
        break;
      }
      if (static_cast<long long>(list.size()) == count) {
        long long listed = count + 1;
        while (!sc_.token().empty()) ++listed;
        sc_.fail(t, "CHANNELS of " + label + " says " + std::to_string(count) + " but lists " +
                        std::to_string(listed) + " channel names, expected " + std::to_string(count) + " names");
      }
      BvhChannel c{};
      if (!channel_from_name(t.text, c)) {
        sc_.fail(t, "unknown channel " + quoted(t) + " in " + label +
                        ", expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation");
      }
      if (std::find(list.begin(), list.end(), c) != list.end()) {
        sc_.fail(t, "channel '" + std::string(bvh_channel_name(c)) + "' listed twice in " + label + ", expected each at most once");
      }
      list.push_back(c);
    }
    bvh_.joints[static_cast<std::size_t>(b.joint)].channels = std::move(list);
    b.has_channels = true;
  }

  void close_block(const Block& b, const Token& brace) {
    if (!b.has_offset) sc_.fail(brace, joint_label(b) + " has no OFFSET, expected OFFSET before '}'");
  }

  void hierarchy() {
    while (!stack_.empty()) {
      const Token t = next();
      Block& top = stack_.back();
      if (t.empty()) {
        sc_.fail(t, "unbalanced braces: " + joint_label(top) + " opened at line " + std::to_string(top.line) +
                        " is never closed, expected '}'");
      }
      if (t.text == "}") {
        close_block(top, t);
        stack_.pop_back();
        continue;
      }
      if (iequals(t.text, "OFFSET")) {
        read_offset(top, t);
      } else if (iequals(t.text, "CHANNELS")) {
        read_channels(top, t);
      } else if (top.end_site) {
        if (iequals(t.text, "JOINT") || iequals(t.text, "End")) {
          sc_.fail(t, joint_label(top) + " contains " + quoted(t) + ", expected only an OFFSET (an End Site has no children)");
        }
        if (iequals(t.text, "MOTION") || iequals(t.text, "ROOT")) {
          sc_.fail(t, "unbalanced braces: " + quoted(t) + " inside " + joint_label(top) + " (opened at line " +
                          std::to_string(top.line) + "), expected '}' first");
        }
        sc_.fail(t, "unknown keyword " + quoted(t) + " in " + joint_label(top) + ", expected OFFSET or '}'");
      } else if (iequals(t.text, "JOINT")) {
        top.has_children = true;
        open_joint(t, top.joint);  // invalidates `top`
      } else if (iequals(t.text, "End")) {
        const Token site = sc_.token();
        if (!iequals(site.text, "Site")) sc_.fail(site, "expected 'Site' after 'End', got " + quoted(site));
        BvhJoint& j = bvh_.joints[static_cast<std::size_t>(top.joint)];
        if (j.has_end_site) sc_.fail(t, joint_label(top) + " has a second End Site, expected at most one");
        j.has_end_site = true;
        top.has_children = true;
        Block b;
        b.joint = top.joint;
        b.end_site = true;
        b.line = t.line;
        expect_open_brace("End Site");
        stack_.push_back(b);  // invalidates `top`
      } else if (iequals(t.text, "MOTION") || iequals(t.text, "ROOT") || iequals(t.text, "HIERARCHY")) {
        sc_.fail(t, "unbalanced braces: " + quoted(t) + " inside " + joint_label(top) + " (opened at line " +
                        std::to_string(top.line) + "), expected '}' first");
      } else {
        sc_.fail(t, "unknown keyword " + quoted(t) + " in " + joint_label(top) +
                        ", expected OFFSET, CHANNELS, JOINT, End Site or '}'");
      }
    }
  }

  // The label of value `c` of a frame, for messages only.
  std::string value_label(int frame, int c) const {
    for (const BvhJoint& j : bvh_.joints) {
      const int n = static_cast<int>(j.channels.size());
      if (c >= j.channel_offset && c < j.channel_offset + n) {
        return "frame " + std::to_string(frame) + " value " + std::to_string(c + 1) + " (" + j.name + " " +
               bvh_channel_name(j.channels[static_cast<std::size_t>(c - j.channel_offset)]) + ")";
      }
    }
    return "frame " + std::to_string(frame) + " value " + std::to_string(c + 1);
  }

  [[noreturn]] void fail_implausible(const Token& at, int frame, int c, double x, double limit) const {
    const bool degrees = limit == limits::kMaxAngleDeg;
    sc_.fail(at, limits::implausible(value_label(frame, c), x, limit,
                                     degrees ? std::string("degrees")
                                             : "units (" + limits::number(limits::kMaxPositionM) + " m at " +
                                                   limits::number(metres_per_unit_) + " m per unit)"));
  }

  [[noreturn]] void fail_count(const Token& at, int frame, long long found, int need) const {
    sc_.fail(at, "frame " + std::to_string(frame) + " has " + std::to_string(found) + " values, the hierarchy's CHANNELS need " +
                     std::to_string(need));
  }

  void motion(int channels) {
    const Token fr = next();
    if (!iequals(fr.text, "Frames:")) {
      sc_.fail(fr, "expected 'Frames:' after MOTION, got " + (fr.empty() ? std::string("the end of the file") : quoted(fr)));
    }
    const Token count_tok = sc_.token();
    const long long frames = sc_.to_int(count_tok, "the frame count");
    if (frames < 0 || frames > std::numeric_limits<int>::max()) {
      sc_.fail(count_tok, "frame count " + std::to_string(frames) + " is out of range, expected 0 to " +
                              std::to_string(std::numeric_limits<int>::max()));
    }
    expect_line_end("the frame count");
    const Token ft = next();
    const Token ft2 = sc_.token();
    if (!iequals(ft.text, "Frame") || !iequals(ft2.text, "Time:")) {
      sc_.fail(ft, "expected 'Frame Time:' after the frame count, got " + (ft.empty() ? std::string("the end of the file") : quoted(ft)));
    }
    const Token time_tok = sc_.token();
    const double dt = sc_.to_double(time_tok, "the frame time");
    if (!(dt > 0)) sc_.fail(time_tok, "Frame Time: " + std::string(time_tok.text) + " is not positive, expected seconds per frame > 0");
    if (dt < limits::kMinFrameTimeS || dt > limits::kMaxFrameTimeS)
      sc_.fail(time_tok, limits::out_of_range("Frame Time:", dt, limits::kMinFrameTimeS, limits::kMaxFrameTimeS, "s per frame"));
    expect_line_end("the frame time");
    sc_.next_line();
    bvh_.frames = static_cast<int>(frames);
    bvh_.frame_time_s = dt;
    if (channels == 0) {
      // Nothing to read per frame, so nothing in the file backs a frame count: a hierarchy
      // without channels and 'Frames: 22222256' made bvh_to_segments build 22 million poses
      // (fuzz_bvh's timeout). Only 'Frames: 0' describes it; any further non-blank line is an
      // error below.
      if (frames > 0)
        sc_.fail(count_tok, "Frames: " + std::to_string(frames) +
                                " for a hierarchy without CHANNELS, which gives its frames no values; expected Frames: 0, or "
                                "CHANNELS on at least one joint");
      frames_lines(0, 0, frames, count_tok.line);
      return;
    }
    // Every value takes at least two bytes ("0 "), which bounds a lying Frames: count.
    const std::size_t want = static_cast<std::size_t>(frames) * static_cast<std::size_t>(channels);
    bvh_.values.reserve(std::min(want, text_size_ / 2 + 1));
    frames_lines(static_cast<int>(frames), channels, frames, count_tok.line);
  }

  void frames_lines(int frames, int channels, long long announced, int frames_line) {
    // Each channel's plausibility limit in file units: degrees for rotations, positions scaled.
    std::vector<double> limit;
    for (const BvhJoint& j : bvh_.joints)
      for (const BvhChannel c : j.channels)
        limit.push_back(bvh_channel_is_rotation(c) ? limits::kMaxAngleDeg : limits::kMaxPositionM / metres_per_unit_);
    for (int f = 0; f < frames; ++f) {
      sc_.skip_empty_lines();
      if (sc_.at_end()) {
        sc_.fail_here("the file ends after " + std::to_string(f) + " of the " + std::to_string(announced) +
                      " frames that 'Frames:' announces (line " + std::to_string(frames_line) + "), expected " +
                      std::to_string(announced) + " frame lines");
      }
      for (int c = 0; c < channels; ++c) {
        const Token v = sc_.token();
        if (v.empty()) fail_count(v, f + 1, c, channels);
        double x = 0;
        if (!parse_finite_double(v.text, x)) sc_.to_double(v, value_label(f + 1, c));  // throws the message
        if (std::abs(x) > limit[static_cast<std::size_t>(c)]) fail_implausible(v, f + 1, c, x, limit[static_cast<std::size_t>(c)]);
        bvh_.values.push_back(x);
      }
      if (!sc_.at_line_end()) {
        const Token extra = sc_.token();
        long long found = channels + 1;
        while (!sc_.token().empty()) ++found;
        fail_count(extra, f + 1, found, channels);
      }
      sc_.next_line();
    }
    sc_.skip_empty_lines();
    if (!sc_.at_end()) {
      const Token t = sc_.token();
      sc_.fail(t, "a frame line beyond the " + std::to_string(announced) + " frames that 'Frames:' announces (line " +
                      std::to_string(frames_line) + "), expected the end of the file");
    }
  }

  std::size_t text_size_;
  double metres_per_unit_;
  TextScanner sc_;
  BvhFile bvh_;
  std::vector<Block> stack_;
  std::unordered_map<std::string, int> first_line_;  // joint name -> line of its first use
};

// The BvhFile invariants (bvh.h). A broken one is a programmer error.
void check_invariants(const BvhFile& bvh, bool for_writing) {
  const std::size_t n = bvh.joints.size();
  POSEMEND_CHECK(n > 0, "a BvhFile needs at least the root joint");
  POSEMEND_CHECK(bvh.joints[0].parent == -1, "joints[0] must be the root");
  std::vector<int> path;  // ancestors of the previous joint, root first
  int offset = 0;
  std::unordered_map<std::string_view, int> names;
  for (std::size_t i = 0; i < n; ++i) {
    const BvhJoint& j = bvh.joints[i];
    if (i > 0) {
      POSEMEND_CHECK(j.parent >= 0 && static_cast<std::size_t>(j.parent) < i, "joint '" + j.name + "': parent index out of order");
      while (!path.empty() && path.back() != j.parent) path.pop_back();
      POSEMEND_CHECK(!path.empty(), "joint '" + j.name + "': joints are not in depth-first order");
    }
    path.push_back(static_cast<int>(i));
    POSEMEND_CHECK(j.channel_offset == offset, "joint '" + j.name + "': channel_offset is not the running channel count");
    POSEMEND_CHECK(j.channels.size() <= 6, "joint '" + j.name + "': more than 6 channels");
    for (std::size_t a = 0; a < j.channels.size(); ++a) {
      for (std::size_t b = a + 1; b < j.channels.size(); ++b) {
        POSEMEND_CHECK(j.channels[a] != j.channels[b], "joint '" + j.name + "': a channel listed twice");
      }
    }
    offset += static_cast<int>(j.channels.size());
    POSEMEND_CHECK(j.offset.allFinite() && j.end_site_offset.allFinite(), "joint '" + j.name + "': non-finite offset");
    if (for_writing) {
      POSEMEND_CHECK(!j.name.empty() && j.name != "{" && j.name != "}", "joint names must be non-empty words");
      POSEMEND_CHECK(std::none_of(j.name.begin(), j.name.end(),
                                  [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }),
                     "joint '" + j.name + "': a name cannot hold blanks");
      POSEMEND_CHECK(names.emplace(j.name, 0).second, "joint '" + j.name + "': duplicate name");
    }
  }
  POSEMEND_CHECK(bvh.frames >= 0, "negative frame count");
  POSEMEND_CHECK(std::isfinite(bvh.frame_time_s) && bvh.frame_time_s > 0, "frame_time_s must be positive");
  POSEMEND_CHECK(bvh.values.size() == static_cast<std::size_t>(bvh.frames) * static_cast<std::size_t>(offset),
                 "values.size() != frames * channel_count()");
  POSEMEND_CHECK(std::all_of(bvh.values.begin(), bvh.values.end(), [](double v) { return std::isfinite(v); }),
                 "non-finite motion value");
}

void append_number(std::string& out, double v) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  POSEMEND_CHECK(ec == std::errc(), "to_chars failed");
  out.append(buf, ptr);
}

void append_indent(std::string& out, std::size_t depth) { out.append(depth, '\t'); }

// m = m * R_axis(angle): the rotation about `axis` applied before m.
inline void post_rotate(Mat3& m, int axis, double rad) {
  const double c = std::cos(rad), s = std::sin(rad);
  const int i = (axis + 1) % 3, k = (axis + 2) % 3;
  const Vec3 ci = m.col(i), ck = m.col(k);
  m.col(i) = c * ci + s * ck;
  m.col(k) = c * ck - s * ci;
}

}  // namespace

const char* bvh_channel_name(BvhChannel c) {
  switch (c) {
    case BvhChannel::Xposition: return "Xposition";
    case BvhChannel::Yposition: return "Yposition";
    case BvhChannel::Zposition: return "Zposition";
    case BvhChannel::Xrotation: return "Xrotation";
    case BvhChannel::Yrotation: return "Yrotation";
    case BvhChannel::Zrotation: return "Zrotation";
  }
  return "?";
}

int bvh_channel_axis(BvhChannel c) { return static_cast<int>(c) % 3; }
bool bvh_channel_is_rotation(BvhChannel c) { return static_cast<int>(c) >= 3; }

int BvhFile::channel_count() const {
  int n = 0;
  for (const BvhJoint& j : joints) n += static_cast<int>(j.channels.size());
  return n;
}

int BvhFile::find(const std::string& name) const {
  for (std::size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

BvhFile parse_bvh(std::string_view text, const std::string& file_name, double metres_per_unit) {
  POSEMEND_CHECK(metres_per_unit >= limits::kMinMetresPerUnit && metres_per_unit <= limits::kMaxMetresPerUnit,
                 "metres_per_unit outside the plausible range (check user input first)");
  return BvhParser(text, file_name, metres_per_unit).run();
}

BvhFile read_bvh(const std::string& path, double metres_per_unit) {
  const std::string text = read_text_file(path);
  return parse_bvh(text, path, metres_per_unit);
}

std::string write_bvh(const BvhFile& bvh) {
  check_invariants(bvh, true);
  std::string out;
  const int channels = bvh.channel_count();
  out.reserve(bvh.joints.size() * 96 + bvh.values.size() * 12 + 64);
  out += "HIERARCHY\n";
  // "OFFSET x y z" at `depth`.
  auto append_offset = [&](std::string& o, std::size_t depth, const auto& v) {
    append_indent(o, depth);
    o += "OFFSET";
    for (int a = 0; a < 3; ++a) {
      o += ' ';
      append_number(o, v[a]);
    }
    o += '\n';
  };
  std::vector<int> open;  // joints whose blocks are open, root first
  auto close_top = [&] {
    const BvhJoint& j = bvh.joints[static_cast<std::size_t>(open.back())];
    const std::size_t depth = open.size();
    if (j.has_end_site) {
      append_indent(out, depth);
      out += "End Site\n";
      append_indent(out, depth);
      out += "{\n";
      append_offset(out, depth + 1, j.end_site_offset);
      append_indent(out, depth);
      out += "}\n";
    }
    open.pop_back();
    append_indent(out, open.size());
    out += "}\n";
  };
  for (std::size_t i = 0; i < bvh.joints.size(); ++i) {
    const BvhJoint& j = bvh.joints[i];
    while (!open.empty() && open.back() != j.parent) close_top();
    const std::size_t depth = open.size();
    append_indent(out, depth);
    out += (i == 0 ? "ROOT " : "JOINT ");
    out += j.name;
    out += '\n';
    append_indent(out, depth);
    out += "{\n";
    append_offset(out, depth + 1, j.offset);
    // Always a CHANNELS line, "CHANNELS 0" included: line-based readers (Blender's) expect
    // one right after OFFSET.
    append_indent(out, depth + 1);
    out += "CHANNELS ";
    out += std::to_string(j.channels.size());
    for (const BvhChannel c : j.channels) {
      out += ' ';
      out += bvh_channel_name(c);
    }
    out += '\n';
    open.push_back(static_cast<int>(i));
  }
  while (!open.empty()) close_top();
  out += "MOTION\nFrames: ";
  out += std::to_string(bvh.frames);
  out += "\nFrame Time: ";
  append_number(out, bvh.frame_time_s);
  out += '\n';
  if (channels > 0) {
    for (int f = 0; f < bvh.frames; ++f) {
      const double* v = bvh.frame(f);
      for (int c = 0; c < channels; ++c) {
        if (c > 0) out += ' ';
        append_number(out, v[c]);
      }
      out += '\n';
    }
  }
  return out;
}

void write_bvh_file(const BvhFile& bvh, const std::string& path) {
  write_file_atomically(path, write_bvh(bvh));  // a broken BvhFile throws before any file is touched
}

SegmentTrack bvh_to_segments(const BvhFile& bvh, double metres_per_unit) {
  check_invariants(bvh, false);
  POSEMEND_CHECK(std::isfinite(metres_per_unit) && metres_per_unit > 0, "metres_per_unit must be positive");
  const std::size_t n = bvh.joints.size();
  const int channels = bvh.channel_count();
  const double deg = std::numbers::pi / 180.0;

  SegmentTrack track;
  track.fps = 1.0 / bvh.frame_time_s;
  track.frames = bvh.frames;
  track.names.reserve(n);
  track.parent.reserve(n);
  std::vector<int> first_child(n, -1);
  std::vector<char> has_position(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const BvhJoint& j = bvh.joints[i];
    track.names.push_back(j.name);
    track.parent.push_back(j.parent);
    if (j.parent >= 0 && first_child[static_cast<std::size_t>(j.parent)] < 0) first_child[static_cast<std::size_t>(j.parent)] = static_cast<int>(i);
    for (const BvhChannel c : j.channels) has_position[i] |= static_cast<char>(!bvh_channel_is_rotation(c));
  }

  // Global transforms of one pose, in file units; reused for every frame.
  std::vector<Mat3> rot(n);
  std::vector<Vec3> pos(n);
  auto ends = [&](Vec3* start, Vec3* end) {
    for (std::size_t i = 0; i < n; ++i) {
      const BvhJoint& j = bvh.joints[i];
      if (first_child[i] >= 0) {
        end[i] = start[static_cast<std::size_t>(first_child[i])];
      } else if (j.has_end_site) {
        end[i] = (pos[i] + rot[i] * j.end_site_offset) * metres_per_unit;
      } else {
        end[i] = start[i];
      }
    }
  };

  // Rest pose: every rotation zero, every joint at its OFFSET.
  track.rest_start_m.resize(n);
  track.rest_end_m.resize(n);
  track.rest_rotation.assign(n, Quat::Identity());
  for (std::size_t i = 0; i < n; ++i) {
    const BvhJoint& j = bvh.joints[i];
    rot[i] = Mat3::Identity();
    pos[i] = j.parent < 0 ? j.offset : Vec3(pos[static_cast<std::size_t>(j.parent)] + j.offset);
    track.rest_start_m[i] = pos[i] * metres_per_unit;
  }
  ends(track.rest_start_m.data(), track.rest_end_m.data());

  const std::size_t total = static_cast<std::size_t>(bvh.frames) * n;
  track.start_m.resize(total);
  track.end_m.resize(total);
  track.rotation.resize(total);
  for (int f = 0; f < bvh.frames; ++f) {
    const double* v = channels > 0 ? bvh.frame(f) : nullptr;
    Vec3* start = track.start_m.data() + track.at(f, 0);
    Quat* q = track.rotation.data() + track.at(f, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const BvhJoint& j = bvh.joints[i];
      Mat3 local = Mat3::Identity();
      // Position channels replace the OFFSET, absent axes 0 (Blender's convention, bvh.h).
      Vec3 t = has_position[i] ? Vec3::Zero() : j.offset;
      const double* jv = v == nullptr ? nullptr : v + j.channel_offset;
      for (std::size_t k = 0; k < j.channels.size(); ++k) {
        const BvhChannel c = j.channels[k];
        if (bvh_channel_is_rotation(c)) {
          post_rotate(local, bvh_channel_axis(c), jv[k] * deg);  // first listed is outermost
        } else {
          t[bvh_channel_axis(c)] = jv[k];
        }
      }
      if (j.parent < 0) {
        rot[i] = local;
        pos[i] = t;
      } else {
        const std::size_t p = static_cast<std::size_t>(j.parent);
        pos[i] = pos[p] + rot[p] * t;
        rot[i] = rot[p] * local;
      }
      start[i] = pos[i] * metres_per_unit;
      q[i] = Quat(rot[i]).normalized();
    }
    ends(start, track.end_m.data() + track.at(f, 0));
  }
  return track;
}

}  // namespace posemend
