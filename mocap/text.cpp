#include "mocap/text.h"

#include <charconv>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include <cmath>
#include <fstream>
#include <sstream>

namespace posemend {

std::string read_text_file(const std::string& path) {
  // A directory opens as a stream whose size reads as ~2^63 (the allocation then fails bare).
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError({path, 0, 0}, "is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError({path, 0, 0}, "cannot open file for reading");
  std::string data;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size < 0) throw InputError({path, 0, 0}, "cannot read file (not a regular file?)");
  data.resize(static_cast<std::size_t>(size));
  in.seekg(0, std::ios::beg);
  if (size > 0 && !in.read(data.data(), size)) throw InputError({path, 0, 0}, "read failed");
  return data;
}

namespace {
bool is_binary_byte(unsigned char c) {
  // Text may hold tabs, newlines, carriage returns, form feeds and UTF-8; anything else below
  // 0x20 (NUL above all) means the file is not one of our text formats.
  return c < 0x20 && c != '\t' && c != '\n' && c != '\r' && c != '\f' && c != '\v';
}
}  // namespace

TextScanner::TextScanner(std::string_view text, std::string file) : text_(text), file_(std::move(file)) {
  const std::size_t probe = std::min<std::size_t>(text_.size(), 1 << 16);
  int line = 1;
  std::size_t line_start = 0;
  for (std::size_t i = 0; i < probe; ++i) {
    const auto c = static_cast<unsigned char>(text_[i]);
    if (c == '\n') {
      ++line;
      line_start = i + 1;
    } else if (is_binary_byte(c)) {
      throw InputError({file_, line, static_cast<int>(i - line_start) + 1},
                       "binary data (byte 0x" + [c] {
                         const char* hex = "0123456789abcdef";
                         return std::string{hex[c >> 4], hex[c & 15]};
                       }() + "), expected a text file");
    }
  }
}

void TextScanner::skip_blanks() {
  while (pos_ < text_.size()) {
    const char c = text_[pos_];
    if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
      ++pos_;
    } else {
      break;
    }
  }
}

bool TextScanner::at_line_end() {
  skip_blanks();
  return pos_ >= text_.size() || text_[pos_] == '\n';
}

void TextScanner::next_line() {
  while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
  if (pos_ < text_.size()) {
    ++pos_;
    ++line_;
    line_start_ = pos_;
  }
}

void TextScanner::skip_empty_lines(char comment) {
  while (pos_ < text_.size()) {
    skip_blanks();
    if (pos_ >= text_.size()) return;
    const char c = text_[pos_];
    if (c == '\n' || (comment != '\0' && c == comment)) {
      next_line();
    } else {
      return;
    }
  }
}

char TextScanner::peek() {
  skip_blanks();
  if (pos_ >= text_.size() || text_[pos_] == '\n') return '\0';
  return text_[pos_];
}

Token TextScanner::token() {
  skip_blanks();
  Token t;
  t.line = line_;
  t.column = column();
  const std::size_t start = pos_;
  while (pos_ < text_.size()) {
    const char c = text_[pos_];
    if (c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v') break;
    ++pos_;
  }
  t.text = text_.substr(start, pos_ - start);
  return t;
}

Token TextScanner::rest_of_line() {
  skip_blanks();
  Token t;
  t.line = line_;
  t.column = column();
  const std::size_t start = pos_;
  while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
  std::size_t end = pos_;
  while (end > start && (text_[end - 1] == ' ' || text_[end - 1] == '\t' || text_[end - 1] == '\r')) --end;
  t.text = text_.substr(start, end - start);
  next_line();
  return t;
}

bool parse_finite_double_slow(std::string_view s, double& out) {
  if (s.empty()) return false;
  const char* first = s.data();
  const char* last = s.data() + s.size();
  if (*first == '+') ++first;  // from_chars rejects a leading '+', which some exporters write
  const auto [ptr, ec] = std::from_chars(first, last, out);
  if (ec != std::errc() || ptr != last) return false;
  return std::isfinite(out);
}

double TextScanner::to_double(const Token& t, const std::string& what) const {
  double v = 0;
  if (t.empty()) fail(t, what + ": missing value, expected a number");
  if (!parse_finite_double(t.text, v)) {
    double probe = 0;
    const char* first = t.text.data();
    const auto [ptr, ec] = std::from_chars(first, first + t.text.size(), probe);
    const bool non_finite = ec == std::errc() && ptr == first + t.text.size();
    fail(t, what + ": '" + std::string(t.text) + "' is " + (non_finite ? "not finite" : "not a number") +
                ", expected a finite number");
  }
  return v;
}

long long TextScanner::to_int(const Token& t, const std::string& what) const {
  long long v = 0;
  if (t.empty()) fail(t, what + ": missing value, expected an integer");
  const char* first = t.text.data();
  const char* last = first + t.text.size();
  if (*first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, v);
  if (ec != std::errc() || ptr != last) fail(t, what + ": '" + std::string(t.text) + "' is not an integer");
  return v;
}

void TextScanner::fail(const Token& at, const std::string& message) const {
  throw InputError(location(at), message);
}

void TextScanner::fail_here(const std::string& message) const { throw InputError(here(), message); }

void write_file_atomically(const std::string& path, std::string_view data) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError({path, 0, 0}, "cannot open '" + tmp + "' for writing");
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError({path, 0, 0}, "write failed (disk full?)");
    }
  }
  commit_temporary_file(tmp, path);
}

void commit_temporary_file(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError({path, 0, 0}, "cannot rename the temporary file into place: " + ec.message());
  }
}

std::string strprintf(const char* format, ...) {
  va_list ap;
  va_start(ap, format);
  va_list copy;
  va_copy(copy, ap);
  const int n = std::vsnprintf(nullptr, 0, format, copy);
  va_end(copy);
  std::string out(n > 0 ? static_cast<std::size_t>(n) : 0, '\0');
  if (n > 0) std::vsnprintf(out.data(), out.size() + 1, format, ap);
  va_end(ap);
  return out;
}

}  // namespace posemend
