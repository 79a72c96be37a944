// The paper's Kinect17 CSV: parse (in both conventions when the file does not say), write back
// and read again (a file posemend writes must read back), as `denoise` and `inspect` do.
#include "fuzz/fuzz_common.h"
#include "mocap/pose_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  for (const Convention c : {Convention::kNative, Convention::kUnity}) {
    fuzz::rejecting_input_errors([&] {
      const PoseCsv csv = parse_pose_csv(fuzz::as_text(data, size), "fuzz.csv", c);
      const std::string text = format_pose_csv(csv.sequence, csv.file_convention);
      try {
        const PoseCsv again = parse_pose_csv(text, "written.csv", csv.file_convention, csv.sequence.fps);
        fuzz::require(again.sequence.frames == csv.sequence.frames, "the same frame count reads back");
      } catch (const InputError& e) {
        std::fprintf(stderr, "%s\n", e.what());
        fuzz::require(false, "a written CSV reads back");
      }
    });
  }
  return 0;
}
