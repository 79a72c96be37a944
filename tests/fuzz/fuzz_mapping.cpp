// The skeleton mapping files (`convert --mapping FILE`, configs/skeletons/*.tsv): the retargeting
// mapping and the point mapping of the sensor layouts (with MSR's default vocabulary and
// without), all on every input.
#include "fuzz/fuzz_common.h"
#include "mocap/msr.h"
#include "mocap/retarget.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  const std::string_view text = fuzz::as_text(data, size);
  fuzz::rejecting_input_errors([&] { (void)parse_mapping(text, "fuzz.tsv"); });
  fuzz::rejecting_input_errors([&] { (void)parse_msr_mapping(text, "fuzz.tsv"); });
  fuzz::rejecting_input_errors([&] {
    const PointMapping m = parse_point_mapping(text, "fuzz.tsv");
    fuzz::require(m.point_count() > 0 && m.points.names.size() == m.points.structural.size(), "a vocabulary");
    fuzz::require(m.points.names.size() == static_cast<std::size_t>(m.point_count()) + m.points.derived.size(), "derived after sensor points");
  });
  return 0;
}
