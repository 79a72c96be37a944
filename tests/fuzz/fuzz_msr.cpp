// MSR Action3D skeleton files, read with the repository's mapping (configs/skeletons/
// msr_action3d.tsv, or $POSEMEND_FUZZ_MSR_MAPPING), as `denoise`, `evaluate` and `inspect` do.
#include <memory>

#include "fuzz/fuzz_common.h"
#include "mocap/msr.h"

namespace {
std::unique_ptr<posemend::MsrMapping> g_mapping;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const std::string path =
      posemend::fuzz::env_or("POSEMEND_FUZZ_MSR_MAPPING", POSEMEND_SOURCE_DIR "/configs/skeletons/msr_action3d.tsv");
  g_mapping = std::make_unique<posemend::MsrMapping>(posemend::read_msr_mapping(path));
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  fuzz::rejecting_input_errors([&] {
    const MsrRecording r = parse_msr(fuzz::as_text(data, size), "fuzz_skeleton3D.txt", *g_mapping);
    fuzz::require(r.points.size() == static_cast<std::size_t>(r.sequence.frames) * kMsrPointCount, "20 points a frame");
    fuzz::require(r.no_skeleton.size() == static_cast<std::size_t>(r.sequence.frames), "a flag a frame");
  });
  return 0;
}
