// The one mapping-file reader (mocap/mapping_file.h): segment mappings (mocap/retarget.h) and
// point mappings (mocap/point_mapping.h, MSR's too) share its grammar, so the same defect gives
// the same located error in both.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <sstream>

#include "mocap/mapping_file.h"
#include "mocap/msr.h"
#include "mocap/point_mapping.h"
#include "mocap/retarget.h"
#include "support/test_support.h"

namespace posemend::test_mapping_file {
namespace {

struct Kind {
  const char* name;
  std::string text;  // a shipped mapping
  std::function<void(const std::string&)> parse;
};

std::vector<Kind> kinds() {
  const std::string dir = test::source_dir() + "/configs/skeletons/";
  return {{"segment (cmu_asf.tsv)", read_text_file(dir + "cmu_asf.tsv"), [](const std::string& t) { (void)parse_mapping(t, "m.tsv"); }},
          {"point (msr_action3d.tsv)", read_text_file(dir + "msr_action3d.tsv"),
           [](const std::string& t) { (void)parse_msr_mapping(t, "m.tsv"); }},
          {"point (kinect_v2.tsv)", read_text_file(dir + "kinect_v2.tsv"), [](const std::string& t) { (void)parse_point_mapping(t, "m.tsv"); }}};
}

// `text` with token `k` (0 = the first) of the line that starts with `first` replaced; `where`
// receives "LINE:COLUMN" of that token.
std::string with_token(const std::string& text, const std::string& first, int k, const std::string& replacement, std::string& where) {
  std::istringstream in(text);
  std::string out, line;
  int number = 0;
  bool done = false;
  while (std::getline(in, line)) {
    ++number;
    if (!done && line.rfind(first + " ", 0) == 0) {
      std::size_t at = 0;
      for (int i = 0; i <= k; ++i) {
        at = line.find_first_not_of(" \t", at);
        if (i < k) at = line.find_first_of(" \t", at);
      }
      const std::size_t end = line.find_first_of(" \t", at);
      where = std::to_string(number) + ":" + std::to_string(at + 1);
      line.replace(at, end == std::string::npos ? std::string::npos : end - at, replacement);
      done = true;
    }
    out += line + "\n";
  }
  EXPECT_TRUE(done) << "no line starts with '" << first << "'";
  return out;
}

// The line that starts with `first`, whole.
std::string line_of(const std::string& text, const std::string& first) {
  const std::size_t at = text.find("\n" + first + " ");
  EXPECT_NE(at, std::string::npos) << first;
  return text.substr(at + 1, text.find('\n', at + 1) - at - 1);
}

int line_count(const std::string& text) { return static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

}  // namespace

TEST(MappingFile, SharedDefectsGiveTheSameLocatedErrorInEveryKind) {
  for (const Kind& kind : kinds()) {
    SCOPED_TRACE(kind.name);
    const auto err = [&](const std::string& text) { return test::input_error_of([&] { kind.parse(text); }); };
    EXPECT_EQ(err(kind.text), "no error");
    std::string where;
    std::string bad = with_token(kind.text, "left_knee", 1, "waist", where);
    EXPECT_EQ(err(bad), "m.tsv:" + where + ": error: parent of 'left_knee' is 'waist', the Kinect17 layout has 'left_hip'");
    bad = with_token(kind.text, "head", 3, "2", where);
    EXPECT_EQ(err(bad), "m.tsv:" + where + ": error: fraction t = 2, expected a value in [0, 1]");
    bad = with_token(kind.text, "head", 3, "half", where);
    EXPECT_EQ(err(bad).rfind("m.tsv:" + where + ": error: ", 0), 0u) << err(bad);
    const std::string twice = kind.text + line_of(kind.text, "left_elbow") + "\n";
    EXPECT_EQ(err(twice), "m.tsv:" + std::to_string(line_count(twice)) + ":1: error: joint 'left_elbow' mapped twice");
    std::string without = kind.text;
    const std::string ankle = line_of(kind.text, "right_ankle") + "\n";
    without.erase(without.find(ankle), ankle.size());
    EXPECT_EQ(err(without), "m.tsv:" + std::to_string(line_count(without) + 1) +
                                ":1: error: joint 'right_ankle' is not mapped, expected all 17 Kinect17 joints");
    EXPECT_EQ(err("left_toe - a 0 a\n").rfind("m.tsv:1:1: error: unknown Kinect17 joint 'left_toe', expected ", 0), 0u);
    EXPECT_EQ(err("# nothing but a comment\n\n").rfind("m.tsv:3:1: error: empty mapping file, expected 'source NAME'", 0), 0u)
        << err("# nothing but a comment\n\n");
  }
}

TEST(MappingFile, SignedAxes) {
  for (const char* token : {"+x", "-x", "+y", "-y", "+z", "-z"}) {
    Vec3 axis = Vec3::Zero();
    ASSERT_TRUE(parse_signed_axis(token, axis)) << token;
    EXPECT_DOUBLE_EQ(axis.norm(), 1.0);
    EXPECT_EQ(signed_axis_text(axis), token);
  }
  Vec3 axis;
  for (const char* token : {"x", "+w", "++", "-xy", "", "frame"}) EXPECT_FALSE(parse_signed_axis(token, axis)) << token;
  EXPECT_EQ(signed_axis_text(Vec3(0.6, 0.6, 0.5)), "+x");
  EXPECT_EQ(signed_axis_text(Vec3(0.1, 0.2, 0.3)), "?");
}

}  // namespace posemend::test_mapping_file
