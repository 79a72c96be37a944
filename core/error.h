// Errors for bad input from outside (files, configs, frames): one exception type whose text
// reads like a compiler's, `FILE:LINE:COL: error: what, and what was expected`, so that editors
// can jump to it. Programmer misuse is not reported this way: see POSEMEND_CHECK and CheckError.
#pragma once

#include <stdexcept>
#include <cstddef>
#include <string>
#include <string_view>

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
  // The message without the location prefix (as given: not made printable).
  const std::string& message() const { return message_; }

 private:
  SourceLocation where_;
  std::string message_;
};

// Formats `FILE:LINE:COL: error: MESSAGE` (parts that are unknown are left out). The file name
// and the message pass through printable(): a message quoting hostile input can neither flood a
// terminal nor drive it.
std::string format_error(const SourceLocation& where, const std::string& message);

// `text` made safe to print: control bytes (below 0x20, and 0x7f) become `\xNN`, and text past
// `max_bytes` is cut and replaced by ` ... [N more bytes]` (never inside an escape). Bytes from
// 0x80 up pass unchanged, so UTF-8 names stay readable.
inline constexpr std::size_t kMaxMessageBytes = 1024;
std::string printable(std::string_view text, std::size_t max_bytes = kMaxMessageBytes);

// The one always-on check for programmer errors (a broken invariant, misuse of an API: wrong
// shapes, a bad spec, a call out of order), used by every layer: POSEMEND_CHECK(cond, detail)
// throws CheckError. Never used for bad input from outside (that is InputError).
//
// CheckError is a std::invalid_argument (so a std::logic_error): a precondition the caller
// broke. what() reads `FILE:LINE: DETAIL` (build DETAIL with the values involved, e.g. the
// shapes), or `FILE:LINE: check failed: COND` when DETAIL is empty.
class CheckError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

[[noreturn]] void check_failed(const char* expr, const char* file, int line, const std::string& detail);

}  // namespace posemend

#define POSEMEND_CHECK(cond, detail)                                        \
  do {                                                                      \
    if (!(cond)) ::posemend::check_failed(#cond, __FILE__, __LINE__, (detail)); \
  } while (false)
