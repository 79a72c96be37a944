// The skeleton mapping files (`convert --mapping FILE`, configs/skeletons/*.tsv): the retargeting
// mapping and the MSR Action3D mapping readers, both on every input.
#include "fuzz/fuzz_common.h"
#include "mocap/msr.h"
#include "mocap/retarget.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  const std::string_view text = fuzz::as_text(data, size);
  fuzz::rejecting_input_errors([&] { (void)parse_mapping(text, "fuzz.tsv"); });
  fuzz::rejecting_input_errors([&] { (void)parse_msr_mapping(text, "fuzz.tsv"); });
  return 0;
}
