// More than one body in one live stream: one StreamDenoiser per body id, created at the body's
// first frame and freed when it is removed, times out or the whole set is reset. `posemend
// stream` (cli/cmd_stream.cpp) and the C ABI's stream (infer/capi, posemend_stream_push_body)
// both run on this class, so a body's output is exactly what a StreamDenoiser of its own gives
// on the same frames.
//
// Body ids are the sensor SDK's (Nuitrack's user id, Azure Kinect's k4abt body id: unsigned 32-bit
// integers); frames that carry none are body 0. The set is bounded against hostile input:
//  - at most `max_bodies` bodies are live; a frame of a new body beyond that is refused
//    (StreamBodyLimitError), with every live body's state unchanged;
//  - a body that got no frame among the last `timeout_frames` frames pushed to the set (of any
//    body: the clock counts frames, not seconds, so that a recording piped in gives the same
//    output at any speed) is dropped and its state freed, before the next frame is placed.
//    0 = never. With B bodies in view at F frames per second, a body vanishes after about
//    timeout_frames / (B F) seconds.
// A lost body (a frame in which no joint is tracked) resets that body's window only
// (StreamDenoiser's contract); the other bodies never see it.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <vector>

#include "infer/denoiser.h"

namespace posemend {

struct StreamBodyLimits {
  int max_bodies = 16;             // live bodies at once, in [1, kMaxStreamBodies]
  std::int64_t timeout_frames = 300;  // frames of the whole stream without one of the body's; 0 = never
  void validate() const;           // std::invalid_argument naming the bad field
};
inline constexpr int kMaxStreamBodies = 1024;

// A new body while max_bodies are live: the frame is refused, nothing changed.
class StreamBodyLimitError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class StreamBodies {
 public:
  // The settings every body's StreamDenoiser is made with (see StreamDenoiser). The denoiser must
  // outlive the set. Throws std::invalid_argument for bad limits or a model with look-ahead.
  StreamBodies(const Denoiser& denoiser, const FilterSettings& filter, double stream_fps = 0, const JointPolicy& policy = {},
               const StreamBodyLimits& limits = {});

  // One frame of body `body` (StreamDenoiser::push's arguments and contract). First drops the
  // bodies that timed out (their ids: take_expired()), then creates the body if it is new
  // (StreamBodyLimitError beyond max_bodies), then pushes. A frame refused with
  // std::invalid_argument (implausible values) changes no body's state and does not advance the
  // clock (bodies already timed out may have been dropped).
  StreamPushResult push(std::uint32_t body, const Vec3* position_m, const Quat* rotation, const float* confidence,
                        Vec3* out_position_m, Quat* out_rotation);

  bool remove(std::uint32_t body);  // frees the body's state; false if it was not live
  void reset();                     // every body removed, the clock back at 0
  // New limits; std::invalid_argument if invalid or if max_bodies is below the live count.
  void set_limits(const StreamBodyLimits& limits);
  const StreamBodyLimits& limits() const { return limits_; }
  int live() const { return static_cast<int>(bodies_.size()); }
  bool has(std::uint32_t body) const { return bodies_.count(body) != 0; }
  // The ids dropped by the timeout since the last call, in the order they were dropped.
  std::vector<std::uint32_t> take_expired();

 private:
  struct Body {
    std::unique_ptr<StreamDenoiser> stream;
    std::int64_t last_frame = 0;  // the clock at its last frame
  };
  void expire();

  const Denoiser& denoiser_;
  FilterSettings filter_;
  double stream_fps_;
  JointPolicy policy_;
  StreamBodyLimits limits_;
  std::map<std::uint32_t, Body> bodies_;
  std::int64_t clock_ = 0;  // frames accepted so far
  std::vector<std::uint32_t> expired_;
};

}  // namespace posemend
