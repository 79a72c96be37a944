// A small locale-free scanner for the line-oriented text formats (ASF, AMC, BVH, CSV, MSR,
// skeleton mappings). It tracks line and column so that every error it raises reads
// `FILE:LINE:COL: error: ...`, and parses numbers with std::from_chars.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "mocap/error.h"

namespace posemend {

// Reads a whole file into memory. Throws InputError naming the path when it cannot be read.
std::string read_text_file(const std::string& path);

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
  // other control bytes), so that no format reader ever tries to parse one.
  TextScanner(std::string_view text, std::string file);

  const std::string& file() const { return file_; }
  bool at_end() const { return pos_ >= text_.size(); }
  int line() const { return line_; }
  int column() const { return static_cast<int>(pos_ - line_start_) + 1; }

  // Skips spaces, tabs and carriage returns (never a newline).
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

  // Number conversions: the whole token must be the number; NaN and infinities are rejected.
  // `what` names the value in the message ("bone 'lfemur' value 2").
  double to_double(const Token& t, const std::string& what) const;
  long long to_int(const Token& t, const std::string& what) const;

  SourceLocation location(const Token& t) const { return {file_, t.line, t.column}; }
  SourceLocation here() const { return {file_, line_, column()}; }
  [[noreturn]] void fail(const Token& at, const std::string& message) const;
  [[noreturn]] void fail_here(const std::string& message) const;

 private:
  std::string_view text_;
  std::string file_;
  std::size_t pos_ = 0;
  std::size_t line_start_ = 0;
  int line_ = 1;
};

// Parses a finite double from the whole of `s` (locale-free). Returns false if `s` is not a
// number or is NaN/inf.
bool parse_finite_double(std::string_view s, double& out);

}  // namespace posemend
