#include "core/error.h"

#include <algorithm>

namespace posemend {

std::string printable(std::string_view text, std::size_t max_bytes) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(std::min(text.size(), max_bytes) + 16);
  std::size_t used = 0;
  for (; used < text.size() && out.size() < max_bytes; ++used) {
    const auto c = static_cast<unsigned char>(text[used]);
    if (c < 0x20 || c == 0x7f) {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  if (used < text.size()) out += " ... [" + std::to_string(text.size() - used) + " more bytes]";
  return out;
}

std::string format_error(const SourceLocation& where, const std::string& message) {
  std::string out = where.file.empty() ? std::string("<input>") : printable(where.file, 256);
  if (where.line > 0) {
    out += ':' + std::to_string(where.line);
    if (where.column > 0) out += ':' + std::to_string(where.column);
  }
  out += ": error: ";
  out += printable(message);
  return out;
}

InputError::InputError(SourceLocation where, const std::string& message)
    : std::runtime_error(format_error(where, message)), where_(std::move(where)), message_(message) {}

void check_failed(const char* expr, const char* file, int line, const std::string& detail) {
  const std::string where = std::string(file) + ":" + std::to_string(line) + ": ";
  throw CheckError(where + (detail.empty() ? std::string("check failed: ") + expr : detail));
}

}  // namespace posemend
