#include "mocap/error.h"

namespace posemend {

std::string format_error(const SourceLocation& where, const std::string& message) {
  std::string out = where.file.empty() ? std::string("<input>") : where.file;
  if (where.line > 0) {
    out += ':' + std::to_string(where.line);
    if (where.column > 0) out += ':' + std::to_string(where.column);
  }
  out += ": error: ";
  out += message;
  return out;
}

InputError::InputError(SourceLocation where, const std::string& message)
    : std::runtime_error(format_error(where, message)), where_(std::move(where)), message_(message) {}

void check_failed(const char* expr, const char* file, int line, const std::string& detail) {
  throw std::logic_error(std::string(file) + ":" + std::to_string(line) + ": internal check failed: " + expr +
                         (detail.empty() ? std::string() : " (" + detail + ")"));
}

}  // namespace posemend
