#include "core/text.h"

#include <charconv>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#if defined(_WIN32)
#include <process.h>  // _getpid
#else
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>
#include <cmath>
#include <fstream>
#include <sstream>

namespace posemend {

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const auto lower = [](char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; };
    if (lower(a[i]) != lower(b[i])) return false;
  }
  return true;
}

namespace {

// Lines and columns are counted in int: a text input larger than that is no motion file.
void check_text_size(const std::string& path, std::size_t size) {
  constexpr auto kMaxBytes = static_cast<std::size_t>(std::numeric_limits<int>::max());
  if (size > kMaxBytes)
    throw InputError({path, 0, 0}, "file of " + std::to_string(size) + " bytes is too large (expected at most " +
                                       std::to_string(kMaxBytes) + " bytes of text)");
}

}  // namespace

#if defined(_WIN32)
// Windows (the runtime's cross build): the same refusals through std::filesystem, then a binary
// read; an ifstream alone would open a directory.
std::string read_text_file(const std::string& path) {
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(st)) throw InputError({path, 0, 0}, "cannot open file for reading");
  if (std::filesystem::is_directory(st)) throw InputError({path, 0, 0}, "is a directory, expected a file");
  if (!std::filesystem::is_regular_file(st))
    throw InputError({path, 0, 0}, "is not a regular file (a device, pipe or socket), expected a file");
  // The size first, as the POSIX path checks fstat's: a file over the limit is refused unread.
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec) check_text_size(path, static_cast<std::size_t>(std::min<std::uintmax_t>(size, std::numeric_limits<std::size_t>::max())));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError({path, 0, 0}, "cannot open file for reading");
  std::ostringstream data;
  data << in.rdbuf();
  if (in.bad()) throw InputError({path, 0, 0}, "read failed");
  std::string text = std::move(data).str();
  check_text_size(path, text.size());
  return text;
}
#else
std::string read_text_file(const std::string& path) {
  // POSIX open + fstat: an ifstream opens a directory and reports a size of 2^63 (then a bare
  // std::bad_alloc); anything that is not a regular file is refused by name.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError({path, 0, 0}, "cannot open file for reading");
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw InputError({path, 0, 0}, std::string("cannot read file: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError({path, 0, 0}, "is a directory, expected a file");
  if (!S_ISREG(st.st_mode)) throw InputError({path, 0, 0}, "is not a regular file (a device, pipe or socket), expected a file");
  const auto size = static_cast<std::size_t>(st.st_size);
  check_text_size(path, size);
  std::string data(size, '\0');
  std::size_t got = 0;
  while (got < size) {
    const ssize_t n = ::read(fd, data.data() + got, size - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError({path, 0, 0}, std::string("read failed: ") + std::strerror(errno));
    if (n == 0) break;  // the file shrank while being read
    got += static_cast<std::size_t>(n);
  }
  data.resize(got);
  return data;
}
#endif

namespace {
bool is_binary_byte(unsigned char c) {
  // Text may hold tabs, newlines, carriage returns, form feeds and UTF-8; anything else below
  // 0x20 (NUL above all) means the file is not one of our text formats.
  return c < 0x20 && c != '\t' && c != '\n' && c != '\r' && c != '\f' && c != '\v';
}
}  // namespace

TextScanner::TextScanner(std::string_view text, std::string file) : text_(text), file_(std::move(file)) {
  // A UTF-8 byte-order mark, which some editors write, is not part of the text: columns count
  // from the character after it, as editors show them.
  if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = line_start_ = 3;
  const std::size_t probe = std::min<std::size_t>(text_.size(), 1 << 16);
  int line = 1;
  std::size_t line_start = pos_;
  for (std::size_t i = pos_; i < probe; ++i) {
    const auto c = static_cast<unsigned char>(text_[i]);
    if (c == '\n' || (c == '\r' && (i + 1 >= text_.size() || text_[i + 1] != '\n'))) {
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
    if (c == ' ' || c == '\t' || c == '\f' || c == '\v') {
      ++pos_;
    } else {
      break;
    }
  }
}

bool TextScanner::at_line_end() {
  skip_blanks();
  return pos_ >= text_.size() || text_[pos_] == '\n' || text_[pos_] == '\r';
}

void TextScanner::next_line() {
  while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r') ++pos_;
  if (pos_ < text_.size()) {
    // LF, CRLF and a bare CR (old Mac files) each end one line.
    if (text_[pos_] == '\r' && pos_ + 1 < text_.size() && text_[pos_ + 1] == '\n') ++pos_;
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
    if (c == '\n' || c == '\r' || (comment != '\0' && c == comment)) {
      next_line();
    } else {
      return;
    }
  }
}

char TextScanner::peek() {
  skip_blanks();
  if (pos_ >= text_.size() || text_[pos_] == '\n' || text_[pos_] == '\r') return '\0';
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
  while (pos_ < text_.size() && text_[pos_] != '\n' && text_[pos_] != '\r') ++pos_;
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

std::string temporary_path_for(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) {
    std::error_code ec;
    const auto st = std::filesystem::status(parent, ec);
    if (!std::filesystem::exists(st)) throw InputError({path, 0, 0}, "the folder '" + printable(parent.string()) + "' does not exist");
    if (!std::filesystem::is_directory(st)) throw InputError({path, 0, 0}, "'" + printable(parent.string()) + "' is not a folder");
  }
#if defined(_WIN32)
  return path + ".tmp." + std::to_string(::_getpid());
#else
  return path + ".tmp." + std::to_string(::getpid());
#endif
}

void write_file_atomically(const std::string& path, std::string_view data) {
  const std::string tmp = temporary_path_for(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError({path, 0, 0}, std::string("cannot create the file: ") + std::strerror(errno));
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
