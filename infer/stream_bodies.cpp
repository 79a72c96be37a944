// StreamBodies (infer/stream_bodies.h): a map of body id to StreamDenoiser, a frame clock for the
// timeout and a cap on the live count.
#include "infer/stream_bodies.h"

#include <string>

namespace posemend {

void StreamBodyLimits::validate() const {
  if (max_bodies < 1 || max_bodies > kMaxStreamBodies)
    throw std::invalid_argument("max_bodies is " + std::to_string(max_bodies) + ", expected 1 .. " + std::to_string(kMaxStreamBodies));
  if (timeout_frames < 0)
    throw std::invalid_argument("body timeout is " + std::to_string(timeout_frames) + " frames, expected >= 0 (0 = never)");
}

StreamBodies::StreamBodies(const Denoiser& denoiser, const FilterSettings& filter, double stream_fps, const JointPolicy& policy,
                           const StreamBodyLimits& limits)
    : denoiser_(denoiser), filter_(filter), stream_fps_(stream_fps), policy_(policy), limits_(limits) {
  limits_.validate();
  // The model and the policy are checked now, not at the first body's first frame.
  StreamDenoiser probe(denoiser_, filter_, stream_fps_, policy_);
}

void StreamBodies::expire() {
  if (limits_.timeout_frames == 0) return;
  for (auto it = bodies_.begin(); it != bodies_.end();) {
    if (clock_ - it->second.last_frame > limits_.timeout_frames) {
      expired_.push_back(it->first);
      it = bodies_.erase(it);
    } else {
      ++it;
    }
  }
}

StreamPushResult StreamBodies::push(std::uint32_t body, const Vec3* position_m, const Quat* rotation, const float* confidence,
                                    Vec3* out_position_m, Quat* out_rotation) {
  expire();
  auto it = bodies_.find(body);
  const bool created = it == bodies_.end();
  if (created) {
    if (live() >= limits_.max_bodies)
      throw StreamBodyLimitError("body " + std::to_string(body) + " refused: " + std::to_string(live()) +
                                 " bodies are live, the most allowed (max_bodies " + std::to_string(limits_.max_bodies) +
                                 "); a body is freed when removed or after " + std::to_string(limits_.timeout_frames) +
                                 " frames without one of its own (0 = never)");
    it = bodies_.emplace(body, Body{std::make_unique<StreamDenoiser>(denoiser_, filter_, stream_fps_, policy_), 0}).first;
  }
  StreamPushResult result = StreamPushResult::kOk;
  try {
    result = it->second.stream->push(position_m, rotation, confidence, out_position_m, out_rotation);
  } catch (const std::invalid_argument&) {
    if (created) bodies_.erase(it);  // a refused first frame leaves no body behind
    throw;
  }
  it->second.last_frame = clock_++;
  return result;
}

bool StreamBodies::remove(std::uint32_t body) { return bodies_.erase(body) != 0; }

void StreamBodies::reset() {
  bodies_.clear();
  expired_.clear();
  clock_ = 0;
}

void StreamBodies::set_limits(const StreamBodyLimits& limits) {
  limits.validate();
  if (limits.max_bodies < live())
    throw std::invalid_argument("max_bodies " + std::to_string(limits.max_bodies) + " is below the " + std::to_string(live()) +
                                " bodies live now (remove some first)");
  limits_ = limits;
}

std::vector<std::uint32_t> StreamBodies::take_expired() {
  std::vector<std::uint32_t> out;
  out.swap(expired_);
  return out;
}

}  // namespace posemend
