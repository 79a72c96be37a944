// `posemend stream` under load and fault (issue 15, item 5): 100,000 valid CSV frames (and
// 20,000 JSON ones) with garbage mixed in at one line in ten (malformed numbers, wrong counts, 1e400, huge values, binary junk,
// deeply nested JSON, bad quaternions, blank and comment lines). Every valid frame is answered,
// in order, exactly as when the valid frames are streamed alone; every garbage line gets exactly
// one error line on stderr, naming its line; blank and comment lines get nothing; the process
// exits with the documented status (1: some line was rejected) and never dies. Needs no shared
// data: a small untrained model on a synthetic walking figure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "infer/model_file.h"
#include "mocap/kinect17.h"
#include "core/text.h"
#include "support/test_models.h"
#include "support/sanitizers.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

namespace posemend::test_stream_soak {
namespace {

// The CSV soak is the issue's: 100,000 valid frames. The JSON parser gets the same kinds of
// garbage over 20,000 frames, which keeps both under half a minute on a loaded 2-core machine.
// Under AddressSanitizer (10x slower here: 90 s for the CSV soak) a fifth of each: every kind
// of garbage still comes over 30 times in each (JSON: 4,000 frames), and the release build runs
// the full soak.
constexpr int kSoakDivisor = POSEMEND_TEST_ASAN ? 5 : 1;
constexpr int kCsvFrames = 100000 / kSoakDivisor;
constexpr int kJsonFrames = 20000 / kSoakDivisor;

using test::shell_quote;

// Frame `f` as a stream line (7 significant digits): the figure's frame f % period, shifted by
// f * 1e-6 m so that every frame is distinct (a marker of its place in the stream).
std::string frame_line(const PoseSequence& s, int f, bool json) {
  const int g = f % s.frames;
  std::string line = json ? "{\"joints\": [" : "";
  char buf[64];
  for (int j = 0; j < kJointCount; ++j) {
    const std::size_t i = PoseSequence::at(g, j);
    const Vec3 p = s.position_m[i] + Vec3(1e-6 * f, 0, 0);
    const Quat& r = s.rotation[i];
    const double v[8] = {p.x(), p.y(), p.z(), r.x(), r.y(), r.z(), r.w(), static_cast<double>(s.confidence[i])};
    if (json) line += j ? ", [" : "[";
    for (int k = 0; k < 8; ++k) {
      std::snprintf(buf, sizeof buf, "%s%.7g", k == 0 ? (json || j == 0 ? "" : ",") : (json ? ", " : ","), v[k]);
      line += buf;
    }
    if (json) line += "]";
  }
  if (json) line += "]}";
  return line;
}

// The k-th kind of garbage, made from a valid line. Each must give exactly one error.
std::string garbage(const std::string& valid, int k, bool json, std::mt19937& rng) {
  auto replace_first_number = [&](const std::string& with) {
    const std::size_t b = json ? valid.find("[[") + 2 : 0;
    const std::size_t e = valid.find(',', b);
    return valid.substr(0, b) + with + valid.substr(e);
  };
  switch (k % 12) {
    case 0: return replace_first_number("1.2.3");
    case 1: return json ? valid.substr(0, valid.size() / 2) : valid.substr(0, valid.rfind(','));  // cut short / one value less
    case 2: return replace_first_number("1e400");
    case 3: return replace_first_number("1e6");
    case 4: return replace_first_number("1e38");
    case 5: {  // binary junk: never a newline, never blank, never '#' first
      std::string junk(1 + rng() % 300, '\0');
      for (char& c : junk) c = static_cast<char>(rng() % 256);
      junk[0] = '\x01';
      for (char& c : junk)
        if (c == '\n') c = '\x02';
      return junk;
    }
    case 6: return std::string(5000, '[') + std::string(5000, ']');
    case 7: return json ? valid + "x" : valid + ",5";  // trailing garbage / one value too many
    case 8: return replace_first_number("nan");
    case 9: {  // a quaternion of norm 3: the first joint's qw
      std::size_t at = json ? valid.find("[[") + 2 : 0;
      for (int c = 0; c < 6; ++c) at = valid.find(',', at) + 1;
      return valid.substr(0, at) + "3" + valid.substr(valid.find(',', at));
    }
    case 10: return std::string(30000, '7');  // one enormous token (its message is capped)
    default: return json ? "{\"joints\": [], \"joints\": []}" : "0x1p3" + valid.substr(valid.find(','));
  }
}

struct Soak {
  std::string input;                     // what the stream gets
  std::string valid_only;                // the valid frames alone
  std::vector<int> garbage_lines;        // 1-based line numbers that must get an error
};

Soak make_soak(const PoseSequence& fig, bool json, int frames) {
  Soak s;
  std::mt19937 rng(15);
  int line = 0, g = 0;
  for (int f = 0; f < frames; ++f) {
    const std::string v = frame_line(fig, f, json);
    s.input += v + "\n";
    s.valid_only += v + "\n";
    ++line;
    if (f % 9 == 4) {  // 11,111 garbage lines, 10% of the 111,111
      if (g % 25 == 24) {
        s.input += g % 50 == 24 ? "\n" : "# a comment\n";  // skipped silently
      } else {
        s.input += garbage(v, g, json, rng) + "\n";
        s.garbage_lines.push_back(line + 1);
      }
      ++line;
      ++g;
    }
  }
  return s;
}

// The line numbers of `stderr`'s error lines, and whether every other line is the summary.
std::vector<int> error_lines(const std::string& err, std::string* other) {
  std::vector<int> lines;
  std::istringstream in(err);
  std::string l;
  while (std::getline(in, l)) {
    int n = 0;
    if (std::sscanf(l.c_str(), "stdin:%d", &n) == 1 && l.find(": error: ") != std::string::npos) {
      lines.push_back(n);
    } else {
      *other += l + "\n";
    }
  }
  return lines;
}

void soak(bool json) {
  const int frames = json ? kJsonFrames : kCsvFrames;
  const std::string dir = test::temp_dir(json ? "soak_json" : "soak_csv");
  const PoseSequence fig = test::walking_figure(90, 30.0);
  const std::string model = dir + "/m.h5";
  ModelFile m = test::fitted_resnet_file(fig, 8, 7, 3, "running-median");
  m.formulation.project_bones = json;  // the JSON soak streams through the bone projection too
  save_model(model, m);
  const Soak s = make_soak(fig, json, frames);
  std::ofstream(dir + "/mixed.txt", std::ios::binary) << s.input;
  std::ofstream(dir + "/valid.txt", std::ios::binary) << s.valid_only;
  const std::string run = test::posemend_binary() + " stream --model " + shell_quote(model) +
                          (json ? " --input-format json --filter one-euro" : " --filter sg-causal");
  std::string ignored;
  ASSERT_EQ(test::run_command("{ " + run + " < " + shell_quote(dir + "/valid.txt") + " > " + shell_quote(dir + "/ref.txt") + " 2> /dev/null; }", &ignored), 0);
  const int rc = test::run_command("{ " + run + " < " + shell_quote(dir + "/mixed.txt") + " > " + shell_quote(dir + "/out.txt") + " 2> " +
                                       shell_quote(dir + "/err.txt") + "; }",
                                   &ignored);
  EXPECT_EQ(rc, 1) << "expected the documented status for rejected lines; " << ignored;
  const std::string err = read_text_file(dir + "/err.txt");
  std::string other;
  const std::vector<int> errors = error_lines(err, &other);
  EXPECT_EQ(errors, s.garbage_lines) << "one error per garbage line, in order; " << errors.size() << " errors for "
                                     << s.garbage_lines.size() << " garbage lines";
  EXPECT_NE(other.find("stream: " + std::to_string(frames) + " frames, " + std::to_string(s.garbage_lines.size()) +
                       " line(s) rejected"),
            std::string::npos)
      << other.substr(0, 2000);
  // Every valid frame answered, in order, exactly as when streamed alone.
  const std::string out = read_text_file(dir + "/out.txt");
  const std::string ref = read_text_file(dir + "/ref.txt");
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), frames);
  EXPECT_TRUE(out == ref) << "the answers differ from those of the valid frames alone";
  if (std::getenv("KEEP") == nullptr) std::filesystem::remove_all(dir);
}

TEST(StreamSoak, CsvHundredThousandFramesWithGarbage) { soak(false); }
TEST(StreamSoak, JsonTwentyThousandFramesWithGarbage) { soak(true); }

}  // namespace
}  // namespace posemend::test_stream_soak
