// ASF skeletons: parse, build the runtime skeleton (hierarchy checks) and pose it at rest
// (every dof value 0) through forward kinematics, as `posemend convert` does.
#include "fuzz/fuzz_common.h"
#include "mocap/amc.h"
#include "mocap/asf.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  fuzz::rejecting_input_errors([&] {
    const AsfSkeleton sk = AsfSkeleton::build(parse_asf(fuzz::as_text(data, size), "fuzz.asf"));
    AmcMotion rest;
    rest.file = "rest";
    rest.frames = 1;
    rest.channel_count = sk.channel_count;
    rest.values.assign(static_cast<std::size_t>(sk.channel_count), 0.0);
    const SegmentTrack t = amc_forward_kinematics(sk, rest);
    fuzz::require(t.frames == 1, "one frame posed");
  });
  return 0;
}
