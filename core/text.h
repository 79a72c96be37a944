// A small locale-free scanner for the line-oriented text formats (ASF, AMC, BVH, CSV, MSR,
// skeleton mappings). It tracks line and column so that every error it raises reads
// `FILE:LINE:COL: error: ...`, and parses numbers with std::from_chars.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/error.h"

namespace posemend {

// ASCII case-insensitive equality (the formats' keywords: "HIERARCHY", "deg", "inf").
bool iequals(std::string_view a, std::string_view b);

// A non-negative int index (the readers count joints, points and frames in int) as a size_t.
constexpr std::size_t idx(int i) { return static_cast<std::size_t>(i); }

// Reads a whole file into memory. Throws InputError naming the path when it cannot be read.
std::string read_text_file(const std::string& path);

// Writes `data` to `path` through a temporary file in the same directory, renamed into place,
// so that no half-written file is ever left under `path`. Throws InputError on failure.
void write_file_atomically(const std::string& path, std::string_view data);
// The temporary name a file is written under before commit_temporary_file renames it into place
// (PATH.tmp.PID, in PATH's folder). Throws InputError naming PATH and its folder when that folder
// does not exist or is not a folder, so the error names what the user gave, not the temporary.
std::string temporary_path_for(const std::string& path);

// Renames the finished temporary file `tmp` onto `path` (removing `tmp` if that fails, and
// throwing InputError naming `path`). The last step of every atomic write.
void commit_temporary_file(const std::string& tmp, const std::string& path);

// printf into a std::string (for messages and report lines).
std::string strprintf(const char* format, ...) __attribute__((format(printf, 1, 2)));

// std::from_chars behind parse_finite_double, for what the fast path declines.
bool parse_finite_double_slow(std::string_view s, double& out);

namespace detail {
// Clinger's fast path: a decimal with at most 15 significant digits and a power-of-ten
// exponent of magnitude <= 22 converts exactly (both factors are exact doubles and one IEEE
// multiplication or division rounds correctly). Motion files are almost all such numbers;
// everything else goes to std::from_chars. Returns false when the fast path does not apply.
inline bool clinger_fast_path(const char* p, const char* last, double& out) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                      1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  bool negative = false;
  if (p != last && (*p == '-' || *p == '+')) negative = *p++ == '-';
  std::uint64_t mantissa = 0;
  int digits = 0, exponent = 0;
  bool any = false;
  while (p != last && *p >= '0' && *p <= '9') {
    if (mantissa != 0 || *p != '0') ++digits;
    mantissa = mantissa * 10 + static_cast<std::uint64_t>(*p++ - '0');
    any = true;
    if (digits > 15) return false;
  }
  if (p != last && *p == '.') {
    ++p;
    while (p != last && *p >= '0' && *p <= '9') {
      if (mantissa != 0 || *p != '0') ++digits;
      mantissa = mantissa * 10 + static_cast<std::uint64_t>(*p++ - '0');
      --exponent;
      any = true;
      if (digits > 15) return false;
    }
  }
  if (!any) return false;
  if (p != last && (*p == 'e' || *p == 'E')) {
    ++p;
    bool exp_negative = false;
    if (p != last && (*p == '-' || *p == '+')) exp_negative = *p++ == '-';
    int e = 0;
    bool exp_digits = false;
    while (p != last && *p >= '0' && *p <= '9') {
      e = e * 10 + (*p++ - '0');
      exp_digits = true;
      if (e > 1000) return false;
    }
    if (!exp_digits) return false;
    exponent += exp_negative ? -e : e;
  }
  if (p != last) return false;
  const double m = static_cast<double>(mantissa);
  if (exponent >= 0 && exponent <= 22) out = m * kPow10[exponent];
  else if (exponent < 0 && exponent >= -22) out = m / kPow10[-exponent];
  else return false;
  if (negative) out = -out;
  return true;
}
}  // namespace detail

// Parses a finite double from the whole of `s` (locale-free). Returns false if `s` is not a
// number or is NaN/inf.
inline bool parse_finite_double(std::string_view s, double& out) {
  return detail::clinger_fast_path(s.data(), s.data() + s.size(), out) || parse_finite_double_slow(s, out);
}


// A whitespace-delimited token and where it starts.
struct Token {
  std::string_view text;
  int line = 0;
  int column = 0;
  bool empty() const { return text.empty(); }
};

class TextScanner {
 public:
  // `text` must outlive the scanner. Throws InputError when the text looks binary (NUL or
  // other control bytes), so that no format reader ever tries to parse one. A UTF-8 byte-order
  // mark at the start is skipped (columns count from the character after it); LF, CRLF and a
  // bare CR each end a line.
  TextScanner(std::string_view text, std::string file);

  const std::string& file() const { return file_; }
  bool at_end() const { return pos_ >= text_.size(); }
  int line() const { return line_; }
  int column() const { return static_cast<int>(pos_ - line_start_) + 1; }

  // Skips spaces, tabs, form feeds and vertical tabs (never a line end: LF or CR).
  void skip_blanks();
  // True when only blanks remain on the current line (or the input is exhausted).
  bool at_line_end();
  // Moves to the start of the next line, discarding the rest of this one.
  void next_line();
  // Skips blank lines and lines whose first non-blank character is `comment` (if non-zero).
  void skip_empty_lines(char comment = '\0');
  // The next token on the current line; an empty token (with the position) at the line end.
  Token token();
  // The rest of the current line, blanks trimmed, and moves to the next line.
  Token rest_of_line();
  // Peeks at the next character after blanks on this line ('\0' at line end).
  char peek();

  // The hot path of numeric formats: skips blanks and reads the next token of this line as a
  // finite double into `out`. Returns kEnd (consuming nothing) at the end of the line and kBad,
  // with the scanner at the offending token, when it is not a finite number (the caller then
  // reports it with to_double(token(), ...), which throws the located error).
  enum class Scan { kOk, kEnd, kBad };
  Scan next_double(double& out) {
    const char* p = text_.data() + pos_;
    const char* end = text_.data() + text_.size();
    while (p != end && (*p == ' ' || *p == '\t')) ++p;
    pos_ = static_cast<std::size_t>(p - text_.data());
    if (p == end || *p == '\n' || *p == '\r') return Scan::kEnd;
    last_number_ = pos_;
    const char* q = p;
    while (q != end && *q != ' ' && *q != '\t' && *q != '\r' && *q != '\n' && *q != '\f' && *q != '\v') ++q;
    if (!parse_finite_double(std::string_view(p, static_cast<std::size_t>(q - p)), out)) return Scan::kBad;
    pos_ = static_cast<std::size_t>(q - text_.data());
    return Scan::kOk;
  }

  // Number conversions: the whole token must be the number; NaN and infinities are rejected.
  // `what` names the value in the message ("bone 'lfemur' value 2").
  double to_double(const Token& t, const std::string& what) const;
  long long to_int(const Token& t, const std::string& what) const;

  // Where the number last read by next_double starts (for a range check's message).
  SourceLocation last_number_location() const { return {file_, line_, static_cast<int>(last_number_ - line_start_) + 1}; }

  SourceLocation location(const Token& t) const { return {file_, t.line, t.column}; }
  SourceLocation here() const { return {file_, line_, column()}; }
  [[noreturn]] void fail(const Token& at, const std::string& message) const;
  [[noreturn]] void fail_here(const std::string& message) const;

 private:
  std::string_view text_;
  std::string file_;
  std::size_t pos_ = 0;
  std::size_t line_start_ = 0;
  std::size_t last_number_ = 0;
  int line_ = 1;
};

}  // namespace posemend
