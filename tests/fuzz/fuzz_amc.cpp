// AMC motions against a fixed skeleton, then forward kinematics, as `posemend convert` does.
// The skeleton is $POSEMEND_FUZZ_ASF (scripts/fuzz.sh sets the CMU 02.asf of ../shared, whose
// trials are the seeds) or else tests/data/asf/tiny.asf. Both the lenient and the strict
// reading of a truncated last frame run.
#include <memory>

#include "fuzz/fuzz_common.h"
#include "mocap/amc.h"
#include "mocap/asf.h"

namespace {
std::unique_ptr<posemend::AsfSkeleton> g_skeleton;
}

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const std::string path = posemend::fuzz::env_or("POSEMEND_FUZZ_ASF", POSEMEND_SOURCE_DIR "/tests/data/asf/tiny.asf");
  g_skeleton = std::make_unique<posemend::AsfSkeleton>(posemend::AsfSkeleton::build(posemend::read_asf(path)));
  std::fprintf(stderr, "fuzz_amc: skeleton %s (%d segments)\n", path.c_str(), g_skeleton->segment_count());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  for (const bool strict : {false, true}) {
    fuzz::rejecting_input_errors([&] {
      const AmcMotion m = parse_amc(fuzz::as_text(data, size), "fuzz.amc", *g_skeleton, AmcOptions{strict});
      fuzz::require(m.values.size() == static_cast<std::size_t>(m.frames) * static_cast<std::size_t>(m.channel_count),
                    "values are frames x channels");
      const SegmentTrack t = amc_forward_kinematics(*g_skeleton, m);
      fuzz::require(t.frames == m.frames, "every frame posed");
    });
  }
  return 0;
}
