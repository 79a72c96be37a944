// Every JSON document goes through parse_json_text: nesting, duplicate keys and out-of-range
// numbers are refused with a location; error messages are printable and bounded.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "core/error.h"
#include "core/json_config.h"
#include "infer/pose_json.h"
#include "support/test_support.h"

namespace test_json_limits {

using namespace posemend;

namespace {

std::string error_of(const std::string& text, const std::string& source = "c.json", int line = 0) {
  try {
    parse_json_text(text, source, line);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(JsonLimits, DeepNestingIsALocatedErrorNotAStackOverflow) {
  // 100,000 levels crashed nlohmann's recursive parser (SIGSEGV) before the limit.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_EQ(error_of(deep), "c.json:1:257: error: JSON nested deeper than 256 levels");
  const std::string objects = "{\"a\":\n" + std::string(300, '[') + std::string(300, ']') + "}";
  EXPECT_EQ(error_of(objects), "c.json:2:256: error: JSON nested deeper than 256 levels");
  // Exactly at the limit is fine.
  const std::string ok = std::string(256, '[') + std::string(256, ']');
  EXPECT_NO_THROW(parse_json_text(ok, "c.json"));
  // Brackets inside strings do not count.
  EXPECT_NO_THROW(parse_json_text("{\"a\": \"" + std::string(1000, '[') + "\"}", "c.json"));
}

TEST(JsonLimits, DuplicateKeysAreRefusedWhereTheSecondOneIs) {
  EXPECT_EQ(error_of("{\"epochs\": 3,\n \"epochs\": 4}"),
            "c.json:2:2: error: duplicate key \"epochs\" in one object (each key may appear once)");
  // The same key in two different objects, or as a value, is fine.
  EXPECT_NO_THROW(parse_json_text(R"({"a": {"a": 1}, "b": {"a": "a"}, "c": ["a", "a"]})", "c.json"));
  EXPECT_NO_THROW(parse_json_text(R"([{"a": 1}, {"a": 2}])", "c.json"));
  // Escapes are compared decoded: "\u0061" is "a".
  EXPECT_NE(error_of(R"({"a": 1, "\u0061": 2})").find("duplicate key \"a\""), std::string::npos);
  // A key with an escaped quote is one key.
  EXPECT_NO_THROW(parse_json_text(R"({"a\"b": 1, "a": 2})", "c.json"));
}

TEST(JsonLimits, NumbersBeyondADoubleAreLocatedErrors) {
  // nlohmann reported 1e400 as "[json.exception.out_of_range.406] number overflow" with no file.
  EXPECT_EQ(error_of("{\"sigma\":\n  1e400}"),
            "c.json:2:3: error: number 1e400 is out of the range of a double (about 1.8e308)");
  EXPECT_NE(error_of("[-1e400]").find("number -1e400 is out of the range"), std::string::npos);
  EXPECT_NE(error_of("[" + std::string(400, '9') + "]").find("is out of the range of a double"), std::string::npos);
  // An underflow reads as a tiny number or zero, as strtod does; large but finite is accepted here
  // (plausibility limits belong to each key).
  EXPECT_NO_THROW(parse_json_text("[1e-400, 1e308, -1.7e308, 18446744073709551615]", "c.json"));
}

TEST(JsonLimits, SyntaxErrorsKeepTheirLocation) {
  EXPECT_NE(error_of("{\"a\": 1,\n  \"b\" 2}").find("c.json:2:7: error: invalid JSON: syntax error"), std::string::npos);
  EXPECT_NE(error_of("{\"a\": tru}", "stdin", 12).find("stdin:12:"), std::string::npos);
}

TEST(JsonLimits, FilesGoThroughTheSameLimits) {
  const test::TempDir tmp("json_limits");
  const std::string& dir = tmp.path();
  const std::string path = dir + "/deep.json";
  std::ofstream(path) << std::string(5000, '[') << std::string(5000, ']');
  try {
    read_json_file(path);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":1:257: error: JSON nested deeper than 256 levels");
  }
}

TEST(JsonLimits, StreamJsonLinesAreLimitedToo) {
  // A stream line with 1e400 was an exception that aborted the whole stream.
  try {
    parse_stream_json_line("{\"joints\": [[1e400, 0, 0, 1]]}", {"stdin", 7, 0});
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "stdin:7:14: error: number 1e400 is out of the range of a double (about 1.8e308)");
  }
  EXPECT_THROW(parse_stream_json_line(std::string(100000, '[') + std::string(100000, ']'), {"stdin", 1, 0}), InputError);
}

TEST(Printable, ControlBytesAreEscapedAndLengthIsCapped) {
  EXPECT_EQ(printable("a\x1b[31mb\nc\x7f"), "a\\x1b[31mb\\x0ac\\x7f");
  EXPECT_EQ(printable("caf\xc3\xa9"), "caf\xc3\xa9");  // UTF-8 passes
  EXPECT_EQ(printable(std::string(10, 'x'), 4), "xxxx ... [6 more bytes]");
  // An escape is never cut: the cap is checked between input bytes.
  EXPECT_EQ(printable("ab\x01", 3), "ab\\x01");
}

TEST(Printable, InputErrorMessagesAreBounded) {
  // A 20 MB token gave a 20 MB message; now every message stops near kMaxMessageBytes.
  const std::string token(20'000'000, 'z');
  const InputError e({"big\x1b.csv", 3, 4}, "bad number '" + token + "'");
  const std::string what = e.what();
  EXPECT_LT(what.size(), kMaxMessageBytes + 100);
  EXPECT_EQ(what.rfind("big\\x1b.csv:3:4: error: bad number 'zzz", 0), 0u) << what.substr(0, 80);
  EXPECT_NE(what.find("more bytes]"), std::string::npos);
}

}  // namespace test_json_limits
