// BVH: parse, write back (the header promises parse_bvh(write_bvh(b)) == b exactly) and forward
// kinematics of every frame, as `posemend convert` and `denoise` do.
#include "fuzz/fuzz_common.h"
#include "mocap/bvh.h"

namespace {
bool same(const posemend::BvhFile& a, const posemend::BvhFile& b) {
  if (a.frames != b.frames || a.frame_time_s != b.frame_time_s || a.values != b.values || a.joints.size() != b.joints.size())
    return false;
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    const auto& x = a.joints[i];
    const auto& y = b.joints[i];
    if (x.name != y.name || x.parent != y.parent || x.offset != y.offset || x.channels != y.channels ||
        x.has_end_site != y.has_end_site || (x.has_end_site && x.end_site_offset != y.end_site_offset) ||
        x.channel_offset != y.channel_offset)
      return false;
  }
  return true;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  fuzz::rejecting_input_errors([&] {
    const BvhFile bvh = parse_bvh(fuzz::as_text(data, size), "fuzz.bvh");
    const std::string text = write_bvh(bvh);
    BvhFile again;
    try {
      again = parse_bvh(text, "written.bvh");
    } catch (const InputError& e) {
      std::fprintf(stderr, "%s\n", e.what());
      fuzz::require(false, "a written BVH reads back");
    }
    fuzz::require(same(bvh, again), "parse_bvh(write_bvh(b)) == b");
    const SegmentTrack t = bvh_to_segments(bvh, 0.056444);
    fuzz::require(t.frames == bvh.frames, "every frame posed");
  });
  return 0;
}
