// The one reader of skeleton mapping files (configs/skeletons/*.tsv): the grammar both kinds
// share, parsed once. A mapping file says how the 17 Kinect17 joints are made from a source:
//   - segment mappings (mocap/retarget.h: ASF/AMC and BVH skeletons), joint lines
//     `JOINT PARENT POSITION_SEGMENT T ROTATION_SEGMENT CANONICAL_AXIS`;
//   - point mappings (mocap/point_mapping.h: sensors and MSR Action3D), joint lines
//     `JOINT PARENT POINT_A T POINT_B` and statements of their own (points, axes, units, ...).
// Shared: whitespace-separated tokens, '#' comment lines, blank lines, one statement per line,
// `source NAME`, a joint line opened by a Kinect17 joint name and its parent (which must agree
// with mocap/kinect17.h, so that the file reads on its own), a fraction t in [0, 1], signed
// axes (+x -x +y -y +z -z), and every one of the 17 joints mapped exactly once. Every error is an
// InputError at the offending token: `file:line:column: error: ...`.
#pragma once

#include <array>
#include <functional>
#include <string>
#include <string_view>

#include "core/error.h"
#include "core/text.h"
#include "mocap/kinect17.h"

namespace posemend {

// A signed axis token (+x -x +y -y +z -z) as a unit vector; false for anything else.
bool parse_signed_axis(std::string_view token, Vec3& axis);
// The token of a unit axis vector ("+x", ..., "?" when `axis` is not along one).
std::string signed_axis_text(const Vec3& axis);

class MappingFileReader {
 public:
  // `text` must outlive the reader. `empty_message` is the error for a file with no statement;
  // `unknown_joint_hint`, when not empty, is what an unknown first word may also be
  // ("a statement (source, points, ...)"), for the formats that have statements of their own.
  MappingFileReader(std::string_view text, const std::string& file_name, std::string empty_message,
                    std::string unknown_joint_hint = "");

  // Reads every statement: blank and comment lines are skipped, `source NAME` sets source(), and
  // each other line is handed to `statement` with its first token, which reads the rest of the
  // line (and moves to the next, e.g. through end_line). At the end of the file `at_end` (when
  // given) makes the format's own checks, then every one of the 17 joints must have been mapped.
  void read(const std::function<void(const Token& first)>& statement, const std::function<void()>& at_end = nullptr);

  // A joint line's start: `first` must be a Kinect17 joint not mapped before, followed by its
  // parent in the layout. Returns the joint's index; where() of it is s.location(first).
  int joint_head(const Token& first);
  // A Kinect17 joint name (e.g. after `leaf`): its index, or a located error.
  int joint(const Token& t);
  // The next token as a fraction t in [0, 1].
  double fraction();
  // Fails unless only blanks remain ("unexpected 'X', expected <expected>"), then moves to the
  // next line.
  void end_line(const std::string& expected);
  TextScanner& scanner() { return s_; }
  const std::string& source() const { return source_; }

 private:
  TextScanner s_;
  std::string empty_message_, unknown_joint_hint_;
  std::string source_;
  std::array<bool, kJointCount> seen_{};
};

}  // namespace posemend
