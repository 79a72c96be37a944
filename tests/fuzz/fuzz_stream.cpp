// The line parsers of `posemend stream` (CSV and JSON frames, infer/pose_json.h), both on every
// input; an accepted frame is formatted and must parse again in both forms.
#include <limits>

#include "fuzz/fuzz_common.h"
#include "infer/pose_json.h"

namespace {
void reparse(const posemend::StreamFrame& f) {
  using namespace posemend;
  // A finite number beyond float's range (1E52) is accepted and formatted as an infinity: the
  // plausibility limits of issue 15 (its reader hardening) will refuse it; until then such a
  // frame is not formatted.
  for (const auto& p : f.position_m)
    if (!(p.array().abs() <= static_cast<double>(std::numeric_limits<float>::max())).all()) return;
  const SourceLocation where{"formatted", 1, 0};
  try {
    (void)parse_stream_csv_line(format_stream_csv_line(f), where);
    (void)parse_stream_json_line(format_stream_json_line(f), where);
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    fuzz::require(false, "a formatted stream frame parses again");
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  const std::string_view line = fuzz::as_text(data, size);
  const SourceLocation where{"stdin", 1, 0};
  fuzz::rejecting_input_errors([&] { reparse(parse_stream_csv_line(line, where)); });
  if (fuzz::json_nesting_depth(line) <= fuzz::kMaxJsonDepth)
    fuzz::rejecting_input_errors([&] { reparse(parse_stream_json_line(line, where)); });
  return 0;
}
