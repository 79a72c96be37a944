#include "mocap/mapping_file.h"

#include <cmath>
#include <utility>

namespace posemend {

bool parse_signed_axis(std::string_view token, Vec3& axis) {
  if (token.size() != 2 || (token[0] != '+' && token[0] != '-') || token[1] < 'x' || token[1] > 'z') return false;
  axis = Vec3::Unit(token[1] - 'x') * (token[0] == '-' ? -1.0 : 1.0);
  return true;
}

std::string signed_axis_text(const Vec3& axis) {
  for (int i = 0; i < 3; ++i)
    if (std::abs(axis[i]) > 0.5) return std::string(axis[i] > 0 ? "+" : "-") + "xyz"[i];
  return "?";
}

MappingFileReader::MappingFileReader(std::string_view text, const std::string& file_name, std::string empty_message,
                                     std::string unknown_joint_hint)
    : s_(text, file_name), empty_message_(std::move(empty_message)), unknown_joint_hint_(std::move(unknown_joint_hint)) {}

void MappingFileReader::read(const std::function<void(const Token& first)>& statement, const std::function<void()>& at_end) {
  s_.skip_empty_lines('#');
  if (s_.at_end()) s_.fail_here(empty_message_);
  while (true) {
    s_.skip_empty_lines('#');
    if (s_.at_end()) break;
    const Token first = s_.token();
    if (first.text == "source") {
      source_ = std::string(s_.rest_of_line().text);
      continue;
    }
    statement(first);
  }
  if (at_end) at_end();
  for (int j = 0; j < kJointCount; ++j)
    if (!seen_[idx(j)])
      s_.fail_here("joint '" + std::string(kJointNames[idx(j)]) + "' is not mapped, expected all 17 Kinect17 joints");
}

int MappingFileReader::joint(const Token& t) {
  const int j = joint_index(t.text);
  if (j < 0) s_.fail(t, "unknown Kinect17 joint '" + std::string(t.text) + "', expected a name from mocap/kinect17.h");
  return j;
}

int MappingFileReader::joint_head(const Token& first) {
  const int j = joint_index(first.text);
  if (j < 0)
    s_.fail(first, "unknown Kinect17 joint '" + std::string(first.text) + "', expected " + unknown_joint_hint_ +
                       (unknown_joint_hint_.empty() ? "" : " or ") + "a name from mocap/kinect17.h");
  if (seen_[idx(j)]) s_.fail(first, "joint '" + std::string(first.text) + "' mapped twice");
  seen_[idx(j)] = true;
  const Token parent = s_.token();
  const int want_parent = kJointParent[idx(j)];
  const std::string want_parent_name = want_parent < 0 ? "-" : std::string(kJointNames[idx(want_parent)]);
  if (parent.text != want_parent_name)
    s_.fail(parent, "parent of '" + std::string(first.text) + "' is '" + std::string(parent.text) + "', the Kinect17 layout has '" +
                        want_parent_name + "'");
  return j;
}

double MappingFileReader::fraction() {
  const Token t = s_.token();
  const double v = s_.to_double(t, "fraction t");
  if (v < 0 || v > 1) s_.fail(t, "fraction t = " + std::string(t.text) + ", expected a value in [0, 1]");
  return v;
}

void MappingFileReader::end_line(const std::string& expected) {
  if (!s_.at_line_end()) {
    const Token extra = s_.token();
    s_.fail(extra, "unexpected '" + std::string(extra.text) + "', expected " + expected);
  }
  s_.next_line();
}

}  // namespace posemend
