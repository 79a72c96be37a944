#include "mocap/segments.h"

namespace posemend {

int SegmentTrack::find(const std::string& name) const {
  for (int i = 0; i < segment_count(); ++i)
    if (names[static_cast<std::size_t>(i)] == name) return i;
  return -1;
}

}  // namespace posemend
