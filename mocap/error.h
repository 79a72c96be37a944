// Errors for bad input from outside (files, configs, frames): one exception type whose text
// reads like a compiler's, `FILE:LINE:COL: error: what, and what was expected`, so that editors
// can jump to it. Programmer misuse is not reported this way: see POSEMEND_CHECK.
#pragma once

#include <stdexcept>
#include <string>

namespace posemend {

// Where in a text input something was found. line and column are 1-based; 0 means "unknown"
// (then the text omits them: `FILE: error: ...`).
struct SourceLocation {
  std::string file;
  int line = 0;
  int column = 0;
};

// The one error type for bad input. what() is the full formatted message.
class InputError : public std::runtime_error {
 public:
  InputError(SourceLocation where, const std::string& message);
  const SourceLocation& where() const { return where_; }
  // The message without the location prefix.
  const std::string& message() const { return message_; }

 private:
  SourceLocation where_;
  std::string message_;
};

// Formats `FILE:LINE:COL: error: MESSAGE` (parts that are unknown are left out).
std::string format_error(const SourceLocation& where, const std::string& message);

// Always-on check for programmer errors (a broken invariant, misuse of an API): throws
// std::logic_error with the source file and line. Never used for bad input.
[[noreturn]] void check_failed(const char* expr, const char* file, int line, const std::string& detail);

}  // namespace posemend

#define POSEMEND_CHECK(cond, detail)                                        \
  do {                                                                      \
    if (!(cond)) ::posemend::check_failed(#cond, __FILE__, __LINE__, (detail)); \
  } while (false)
