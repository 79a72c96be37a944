// More than one body in a live stream (issue 14 item 5): StreamBodies (infer/stream_bodies.h)
// against one StreamDenoiser per body, the cap and the timeout, and `posemend stream` with body
// ids in CSV and JSON lines, including the located errors for bad ids. The C ABI's body calls are
// in tests/test_capi.cpp (CApiBodies), the bindings' in tests/capi/csharp and tests/python.
//
// Exact equality below is deliberate: a body of a StreamBodies IS a StreamDenoiser, pushed through
// the very same compiled StreamDenoiser::push on the very same doubles as the reference
// StreamDenoiser of its own (the GEMM kernels use unaligned, masked loads, so where the buffers
// lie in memory cannot change the order of a sum). Likewise, the CLI runs compare the text that
// one binary prints for the same frames interleaved and alone.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <limits>
#include <optional>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "infer/denoiser.h"
#include "infer/artifact.h"
#include "infer/pose_json.h"
#include "infer/stream_bodies.h"
#include "core/error.h"
#include "core/text.h"
#include "support/test_models.h"
#include "support/test_support.h"
#include "support/walking_figure.h"

namespace posemend::test_stream_bodies {
namespace {

using test::run_command;

// Two people: the walking figure at two phases, shifted apart, with occlusions (a wrist for a
// while, an elbow every third frame) and, for the second, one lost frame (no joint tracked).
PoseSequence person(int frames, double phase, double shift_x, int lost_frame = -1) {
  PoseSequence s = test::walking_figure(frames, 30, phase);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < kJointCount; ++j) s.position_m[PoseSequence::at(f, j)].x() += shift_x;
  for (int f = 6; f < 14 && f < frames; ++f) s.confidence[PoseSequence::at(f, kRightWrist)] = 0.0f;
  for (int f = 2; f < frames; f += 3) s.confidence[PoseSequence::at(f, kLeftElbow)] = 0.0f;
  if (lost_frame >= 0)
    for (int j = 0; j < kJointCount; ++j) s.confidence[PoseSequence::at(lost_frame, j)] = 0.0f;
  return s;
}

// The live formulation (residual, a window of 4): the ring, the hold and the restart after a lost
// frame are per-body state that must not leak between bodies.
ModelFile live_model_file() {
  Formulation f;
  f.kind = Formulation::Kind::kResidual;
  f.bound = 0.2;
  f.occluded_bound = 0.5;
  f.window = 4;
  return test::fitted_formulation_file(person(40, 0, 0), f, 32, 3, 4, 0.05f, "running-median");
}

struct Frame {
  std::array<Vec3, kJointCount> position_m;
  std::array<Quat, kJointCount> rotation;
  bool operator==(const Frame& o) const {
    for (std::size_t j = 0; j < kJointCount; ++j)
      if (position_m[j] != o.position_m[j] || rotation[j].coeffs() != o.rotation[j].coeffs()) return false;
    return true;
  }
};

// Pushes frame f of s through `push` (a StreamDenoiser's or a body's), returns the output.
template <class Push>
Frame push_frame(const PoseSequence& s, int f, Push&& push) {
  Frame out;
  push(&s.position_m[PoseSequence::at(f, 0)], &s.rotation[PoseSequence::at(f, 0)], &s.confidence[PoseSequence::at(f, 0)],
       out.position_m.data(), out.rotation.data());
  return out;
}

// Frames [from, to) of s through a fresh StreamDenoiser of its own.
std::vector<Frame> alone(const Denoiser& d, const FilterSettings& filter, const PoseSequence& s, int from = 0, int to = -1) {
  StreamDenoiser stream(d, filter);
  std::vector<Frame> out;
  for (int f = from; f < (to < 0 ? s.frames : to); ++f)
    out.push_back(push_frame(s, f, [&](auto... a) { return stream.push(a...); }));
  return out;
}

Frame push_body(StreamBodies& bodies, std::uint32_t body, const PoseSequence& s, int f) {
  return push_frame(s, f, [&](auto... a) { return bodies.push(body, a...); });
}

FilterSettings filter_of(FilterSettings::Kind kind) {
  FilterSettings f;
  f.kind = kind;
  return f;
}

class Bodies : public ::testing::Test {
 protected:
  Denoiser denoiser_{live_model_file()};
  PoseSequence a_ = person(40, 0.0, -0.8), b_ = person(40, 0.37, 0.9, 17);
};

TEST_F(Bodies, TwoInterleavedBodiesGiveEachExactlyItsOwnOutput) {
  for (const auto kind : {FilterSettings::Kind::kNone, FilterSettings::Kind::kSgCausal, FilterSettings::Kind::kOneEuro}) {
    SCOPED_TRACE(static_cast<int>(kind));
    const FilterSettings filter = filter_of(kind);
    const std::vector<Frame> want_a = alone(denoiser_, filter, a_), want_b = alone(denoiser_, filter, b_);
    StreamBodies bodies(denoiser_, filter);
    std::vector<Frame> got_a, got_b;
    for (int f = 0; f < a_.frames; ++f) {  // ids as a sensor gives them: arbitrary, not 0
      got_a.push_back(push_body(bodies, 7, a_, f));
      got_b.push_back(push_body(bodies, 4000000000u, b_, f));
    }
    EXPECT_EQ(bodies.live(), 2);
    for (int f = 0; f < a_.frames; ++f) {
      EXPECT_TRUE(got_a[static_cast<std::size_t>(f)] == want_a[static_cast<std::size_t>(f)]) << "body 7 frame " << f;
      EXPECT_TRUE(got_b[static_cast<std::size_t>(f)] == want_b[static_cast<std::size_t>(f)]) << "body 4e9 frame " << f;
    }
    // The comparison can fail: the two people's outputs differ, and a body fed the other's
    // frames half-way would not match.
    EXPECT_FALSE(got_a[20] == got_b[20]);
  }
}

TEST_F(Bodies, RemovingOrLosingOneBodyLeavesTheOtherUnchanged) {
  const FilterSettings filter = filter_of(FilterSettings::Kind::kSgCausal);
  const std::vector<Frame> want_a = alone(denoiser_, filter, a_);
  StreamBodies bodies(denoiser_, filter);
  std::vector<Frame> got_b;
  for (int f = 0; f < a_.frames; ++f) {
    EXPECT_TRUE(push_body(bodies, 1, a_, f) == want_a[static_cast<std::size_t>(f)]) << "frame " << f;
    if (f == 10) {
      EXPECT_TRUE(bodies.remove(2));  // body 2 left the view; it comes back with its frame 10, afresh
      EXPECT_FALSE(bodies.remove(2));
    }
    got_b.push_back(push_body(bodies, 2, b_, f));  // b_ has a lost frame (17): body 2's own restart
  }
  // Body 2 after its removal is a fresh stream from frame 10 on.
  const std::vector<Frame> want_b = alone(denoiser_, filter, b_, 10);
  for (int f = 10; f < b_.frames; ++f)
    EXPECT_TRUE(got_b[static_cast<std::size_t>(f)] == want_b[static_cast<std::size_t>(f - 10)]) << "body 2 frame " << f;
  EXPECT_FALSE(got_b[12] == alone(denoiser_, filter, b_)[12]);  // without the removal it would differ
}

TEST_F(Bodies, ANewBodyBeyondTheCapIsRefusedAndChangesNothing) {
  const FilterSettings filter = filter_of(FilterSettings::Kind::kSgCausal);
  StreamBodyLimits limits;
  limits.max_bodies = 2;
  limits.timeout_frames = 0;  // never
  StreamBodies bodies(denoiser_, filter, 0, {}, limits);
  const std::vector<Frame> want_a = alone(denoiser_, filter, a_);
  for (int f = 0; f < 5; ++f) {
    push_body(bodies, 1, a_, f);
    push_body(bodies, 2, b_, f);
    try {
      push_body(bodies, 3, b_, f);
      ADD_FAILURE() << "a third body was accepted";
    } catch (const StreamBodyLimitError& e) {
      EXPECT_NE(std::string(e.what()).find("body 3 refused: 2 bodies are live, the most allowed (max_bodies 2)"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(bodies.live(), 2);
  EXPECT_FALSE(bodies.has(3));
  // Body 1 went on as if body 3 had never knocked.
  for (int f = 5; f < 10; ++f) EXPECT_TRUE(push_body(bodies, 1, a_, f) == want_a[static_cast<std::size_t>(f)]) << f;
  // A freed place takes the new body.
  EXPECT_TRUE(bodies.remove(2));
  push_body(bodies, 3, b_, 0);
  EXPECT_TRUE(bodies.has(3));
  // Limits: validated, and never below the live count.
  limits.max_bodies = 1;
  EXPECT_THROW(bodies.set_limits(limits), std::invalid_argument);
  limits.max_bodies = 0;
  EXPECT_THROW(StreamBodies(denoiser_, filter, 0, {}, limits), std::invalid_argument);
  limits.max_bodies = kMaxStreamBodies + 1;
  EXPECT_THROW(StreamBodies(denoiser_, filter, 0, {}, limits), std::invalid_argument);
  limits.max_bodies = 4;
  limits.timeout_frames = -1;
  EXPECT_THROW(StreamBodies(denoiser_, filter, 0, {}, limits), std::invalid_argument);
}

TEST_F(Bodies, ABodySilentForTheTimeoutIsDroppedAndComesBackAfresh) {
  const FilterSettings filter = filter_of(FilterSettings::Kind::kSgCausal);
  StreamBodyLimits limits;
  limits.timeout_frames = 3;
  StreamBodies bodies(denoiser_, filter, 0, {}, limits);
  push_body(bodies, 1, a_, 0);  // clock 0
  push_body(bodies, 1, a_, 1);  // clock 1: body 1's last frame
  push_body(bodies, 2, b_, 0);  // clock 2
  push_body(bodies, 2, b_, 1);  // clock 3
  push_body(bodies, 2, b_, 2);  // clock 4: body 1's frame is among the last 3 (1, 2, 3)
  EXPECT_TRUE(bodies.has(1));
  EXPECT_TRUE(bodies.take_expired().empty());
  push_body(bodies, 2, b_, 3);  // clock 5: the last 3 are 2, 3, 4; body 1 is dropped first
  EXPECT_FALSE(bodies.has(1));
  EXPECT_EQ(bodies.take_expired(), std::vector<std::uint32_t>{1});
  EXPECT_TRUE(bodies.take_expired().empty());
  // Back: a fresh stream (its first output equals a new StreamDenoiser's on that frame).
  EXPECT_TRUE(push_body(bodies, 1, a_, 2) == alone(denoiser_, filter, a_, 2, 3)[0]);
  // Body 2 never noticed: its frames equal its stream alone.
  const std::vector<Frame> want_b = alone(denoiser_, filter, b_);
  EXPECT_TRUE(push_body(bodies, 2, b_, 4) == want_b[4]);
  // A refused frame (implausible) of a new body leaves no body behind and does not tick.
  PoseSequence bad = a_;
  bad.position_m[PoseSequence::at(0, 3)].x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(push_body(bodies, 9, bad, 0), std::invalid_argument);
  EXPECT_FALSE(bodies.has(9));
  // reset(): nothing live, the clock at 0.
  bodies.reset();
  EXPECT_EQ(bodies.live(), 0);
  EXPECT_TRUE(push_body(bodies, 2, b_, 0) == want_b[0]);
}

// ------------------------------------------------------------------------------------------
// posemend stream with body ids

std::string q(const std::string& s) { return "'" + s + "'"; }

// Frame f of s as a stream line (CSV or JSON), with a body id when given.
std::string line_of(const PoseSequence& s, int f, bool json, std::optional<std::uint32_t> body) {
  StreamFrame fr;
  for (int j = 0; j < kJointCount; ++j) {
    fr.position_m[static_cast<std::size_t>(j)] = s.position_m[PoseSequence::at(f, j)];
    fr.rotation[static_cast<std::size_t>(j)] = s.rotation[PoseSequence::at(f, j)];
    fr.confidence[static_cast<std::size_t>(j)] = s.confidence[PoseSequence::at(f, j)];
  }
  fr.body = body;
  return (json ? format_stream_json_line(fr) : format_stream_csv_line(fr)) + "\n";
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

class BodiesCli : public Bodies {
 protected:
  void SetUp() override { write_artifact(dir_ / "live.pmd", live_model_file(), ArtifactPrecision::kFp32); }
  // Runs `posemend stream` on `input`; stdout and stderr into out/err, returns the exit status.
  int stream(const std::string& input, const std::string& options, std::string& out, std::string& err) {
    std::ofstream(dir_ / "in.txt") << input;
    std::string ignored;
    // In braces: run_command appends 2>&1, which must not undo the redirections.
    const int rc = run_command("{ " + q(test::posemend_binary()) + " stream --model " + q(dir_ / "live.pmd") + " " + options + " < " +
                                   q(dir_ / "in.txt") + " > " + q(dir_ / "out.txt") + " 2> " + q(dir_ / "err.txt") + "; }",
                               &ignored);
    out = read_text_file(dir_ / "out.txt");
    err = read_text_file(dir_ / "err.txt");
    return rc;
  }
  test::TempDir dir_{"stream-bodies"};
};

TEST_F(BodiesCli, InterleavedCsvAndJsonBodiesEachGiveTheLinesTheyGiveAlone) {
  for (const bool json : {false, true}) {
    SCOPED_TRACE(json ? "json" : "csv");
    const std::string format = json ? "--input-format json" : "";
    std::string alone_a, alone_b, mixed, err;
    for (int f = 0; f < 20; ++f) {
      alone_a += line_of(a_, f, json, std::nullopt);
      alone_b += line_of(b_, f, json, std::nullopt);
      mixed += line_of(a_, f, json, 12) + line_of(b_, f, json, 0);
    }
    std::string out_a, out_b, out_mixed;
    ASSERT_EQ(stream(alone_a, format, out_a, err), 0) << err;
    ASSERT_EQ(stream(alone_b, format, out_b, err), 0) << err;
    EXPECT_EQ(out_a.find("body"), std::string::npos);  // no id in, none out: the format of before
    ASSERT_EQ(stream(mixed, format, out_mixed, err), 0) << err;
    EXPECT_NE(err.find("stream: 0 body(ies) dropped after --body-timeout, 2 live at the end"), std::string::npos) << err;
    const std::vector<std::string> la = lines_of(out_a), lb = lines_of(out_b), lm = lines_of(out_mixed);
    ASSERT_EQ(lm.size(), 40u);
    ASSERT_EQ(la.size(), 20u);
    for (std::size_t f = 0; f < 20; ++f) {
      // The id comes back first on the line (explicit body 0 too), then the frame's own text.
      EXPECT_EQ(lm[2 * f], (json ? "{\"body\":12," + la[f].substr(1) : "body=12," + la[f])) << f;
      EXPECT_EQ(lm[2 * f + 1], (json ? "{\"body\":0," + lb[f].substr(1) : "body=0," + lb[f])) << f;
      const StreamFrame back = json ? parse_stream_json_line(lm[2 * f], {"out", 1, 0}) : parse_stream_csv_line(lm[2 * f], {"out", 1, 0});
      EXPECT_EQ(back.body, std::optional<std::uint32_t>(12));
    }
  }
}

TEST_F(BodiesCli, BadBodyIdsGetLocatedErrorsAndNoOutputLine) {
  const std::string frame_csv = line_of(a_, 0, false, std::nullopt);
  const std::string frame_json = line_of(a_, 0, true, std::nullopt);
  const std::string numbers = frame_csv.substr(0, frame_csv.size() - 1);
  auto json_with = [&](const std::string& body) { return "{\"body\":" + body + "," + frame_json.substr(1); };
  struct Case {
    bool json;
    std::string line, error;
  };
  const std::vector<Case> cases = {
      {false, "body=-1," + numbers, "stdin:1:6: error: body id '-1': expected body=N with N an integer in [0, 4294967295]"},
      {false, "body=4294967296," + numbers, "stdin:1:6: error: body id '4294967296': expected body=N"},
      {false, "  body=1.5," + numbers, "stdin:1:8: error: body id '1.5': expected body=N"},
      {false, "body=," + numbers, "stdin:1:6: error: body id '': expected body=N"},
      {false, "body:3," + numbers, "stdin:1:1: error: 'body:3': expected body=N"},
      {false, "bodyx," + numbers, "stdin:1:1: error: 'bodyx': expected body=N"},
      {false, numbers + ",body=3", "error: 'body=3': the body id body=N goes first on the line"},
      {false, "body=3,body=4," + numbers, "stdin:1:8: error: 'body=4': the body id body=N goes first on the line"},
      {true, json_with("-3"), "stdin:1: error: /body: expected an integer in [0, 4294967295] (the sensor's body id), got -3"},
      {true, json_with("\"kinect-1\""), "stdin:1: error: /body: expected an integer in [0, 4294967295] (the sensor's body id), got string"},
      {true, json_with("2.5"), "/body: expected an integer in [0, 4294967295] (the sensor's body id), got 2.5"},
      {true, json_with("4294967296"), "/body: expected an integer in [0, 4294967295] (the sensor's body id), got 4294967296"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.line.substr(0, 40));
    std::string out, err;
    // The bad line, then a good one: the stream goes on.
    EXPECT_EQ(stream(c.line + "\n" + (c.json ? frame_json : frame_csv), c.json ? "--input-format json" : "", out, err), 1) << err;
    EXPECT_NE(err.find(c.error), std::string::npos) << err;
    EXPECT_EQ(lines_of(out).size(), 1u) << out;
  }
}

TEST_F(BodiesCli, TheCapRefusesANewBodyAndTheTimeoutDropsASilentOne) {
  std::string text;
  for (int f = 0; f < 6; ++f) text += line_of(a_, f, false, 1) + line_of(b_, f, false, 2);
  text += line_of(b_, 6, false, 3);  // line 13: a third body while two are live
  for (int f = 7; f < 12; ++f) text += line_of(b_, f, false, 2);  // lines 14..18: body 1 silent
  text += line_of(b_, 12, false, 3);  // line 19: body 1 dropped by now (timeout 4), so 3 fits
  std::string out, err;
  EXPECT_EQ(stream(text, "--max-bodies 2 --body-timeout 4", out, err), 1) << err;
  EXPECT_NE(err.find("stdin:13: error: body 3 refused: 2 bodies are live, the most allowed (max_bodies 2)"), std::string::npos) << err;
  EXPECT_NE(err.find("(--max-bodies, --body-timeout)"), std::string::npos) << err;
  // Body 1's last frame was line 11 (the stream's 11th frame, line 13 refused and not counted):
  // frames 12..15 are the 4 after it, and at the 16th (line 17) it is not among the last 4.
  EXPECT_NE(err.find("stdin:17: note: body 1 had no frame among the last 4; dropped, its state freed"), std::string::npos) << err;
  EXPECT_NE(err.find("stream: 1 body(ies) dropped after --body-timeout, 2 live at the end"), std::string::npos) << err;
  const std::vector<std::string> lines = lines_of(out);
  ASSERT_EQ(lines.size(), 18u);
  EXPECT_EQ(lines.back().rfind("body=3,", 0), 0u);
  // Bad limits are usage errors.
  EXPECT_NE(stream(text, "--max-bodies 0", out, err), 0);
  EXPECT_NE(err.find("--max-bodies"), std::string::npos) << err;
  EXPECT_NE(stream(text, "--body-timeout -1", out, err), 0);
  EXPECT_NE(err.find("--body-timeout"), std::string::npos) << err;
}

TEST_F(BodiesCli, SensorLayoutLinesTakeABodyIdWithTheirOwnColumns) {
  // One frame of the Kinect v2 fixture (25 points, one per line there) on one line.
  std::istringstream fixture(read_text_file(test::test_data("sensors/kinect_v2.txt")));
  std::string frame;
  int points = 0;
  for (std::string l; points < 25 && std::getline(fixture, l);)
    if (!l.empty() && l[0] != '#') {
      frame += l + " ";
      ++points;
    }
  ASSERT_EQ(points, 25);
  std::string out, err;
  // Body 5's first frame and body 0's first frame: both fresh, so the same text but the id.
  ASSERT_EQ(stream("body=5 " + frame + "\n" + frame + "\n", "--layout kinect-v2 --filter none", out, err), 0) << err;
  const std::vector<std::string> lines = lines_of(out);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[0], "body=5," + lines[1]);
  // An error in the points is located at the line's own column, the id field counted.
  std::string bad = frame;
  bad.replace(0, 1, "x");
  EXPECT_EQ(stream("body=5," + bad + "\n", "--layout kinect-v2", out, err), 1);
  EXPECT_NE(err.find("stdin:1:8: error: "), std::string::npos) << err;
}

}  // namespace
}  // namespace posemend::test_stream_bodies
