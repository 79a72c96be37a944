// Savitzky-Golay smoothing (the paper's temporal filter, section 3.2.5): each output sample is
// the value, at one position, of the polynomial of order n fitted by least squares to a window
// of m consecutive samples. Samples are equally spaced; the filter has no notion of seconds.
//
// Two modes:
//  - kCentered (offline): sample i is the centre of the window [i - m/2, i + m/2]. The first and
//    last m/2 outputs come from the polynomial fitted to the first (last) m samples, evaluated
//    at their positions: scipy.signal.savgol_filter(x, m, n, mode='interp'). A sequence shorter
//    than m is fitted as a whole with order min(n, length - 1) (scipy raises instead).
//  - kCausal (live): sample i uses samples [i - m + 1, i] only and takes the fitted polynomial
//    at the newest sample, so there is no delay (latency 0 frames) but less smoothing and more
//    overshoot than the centred filter. While fewer than m samples exist (count c < m) it fits
//    all c of them with order min(n, c - 1): the first output equals the first input.
// Both modes return any polynomial of degree <= n unchanged, edges included.
//
// Requirements everywhere: m odd and >= 3, 0 <= n < m; otherwise std::invalid_argument whose
// text names the bad value. Weights are computed in double by least squares (QR of the design
// matrix of the window in a Chebyshev basis on positions scaled to [-1, 1]).
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace posemend {

enum class SavgolMode { kCentered, kCausal };

// The paper's filter (section 3.2.5): the default wherever a Savitzky-Golay filter is configured.
inline constexpr int kDefaultSavgolWindow = 7;
inline constexpr int kDefaultSavgolOrder = 2;
inline constexpr int kMinSavgolWindow = 3;  // the smallest window validate_savgol accepts

// Throws std::invalid_argument unless window is odd, window >= 3 and 0 <= order < window: the
// one rule and the one message, wherever a window comes from (long, so that a command line's
// number is checked before it is narrowed to int).
void validate_savgol(long window, long order);

// Least-squares weights w (size = window_samples) such that sum_k w[k] * y[k] is the value at
// sample position `eval_position` (0 = first sample of the window, fractional allowed) of the
// polynomial of order `order` fitted to y[0 .. window_samples-1]. Requires
// 1 <= window_samples and 0 <= order < window_samples (std::invalid_argument otherwise).
std::vector<double> savgol_weights(int window_samples, int order, double eval_position);

// The centred smoothing coefficients C_{-m/2} .. C_{m/2} (the paper's equation (3)); m = 5,
// n = 2 gives (-3, 12, 17, 12, -3) / 35. Symmetric.
std::vector<double> savgol_coefficients(int window, int order);

// A Savitzky-Golay filter with its weights precomputed once; const and thread-safe to use.
class SavitzkyGolay {
 public:
  SavitzkyGolay(int window, int order);  // throws std::invalid_argument (see validate_savgol)

  int window() const { return window_; }
  int order() const { return order_; }

  // One channel. Requires out.size() == in.size(); in and out must not overlap.
  void filter(std::span<const double> in, std::span<double> out, SavgolMode mode) const;

  // A multi-channel series, frames x channels, row-major (element [f * channels + c]); each
  // channel is filtered independently. Requires in.size() == out.size() == frames * channels,
  // channels >= 1; no overlap.
  void filter_channels(std::span<const double> in, std::span<double> out, int channels,
                       SavgolMode mode) const;

 private:
  friend class SavgolStream;
  // Weights for a full window evaluated at window position j (0..m-1): at_[j * m + k].
  // j = m/2 is the centred filter; j = m-1 is the causal filter once m samples exist.
  std::vector<double> at_;
  // Causal weights while only c < m samples exist: causal_start_[c] has c weights (c = 1..m-1).
  std::vector<std::vector<double>> causal_start_;
  int window_ = 0;
  int order_ = 0;
};

// Convenience wrappers (they build the weights on each call).
void savgol_filter(std::span<const double> in, std::span<double> out, int window, int order,
                   SavgolMode mode);
void savgol_filter_channels(std::span<const double> in, std::span<double> out, int channels,
                            int window, int order, SavgolMode mode);

// Streaming causal filter: push one frame of `channels` values, get the filtered frame. Same
// output as SavitzkyGolay::filter_channels(..., kCausal) over the frames pushed since the last
// reset(). Keeps the last m frames.
class SavgolStream {
 public:
  SavgolStream(int window, int order, int channels);  // throws std::invalid_argument
  // Requires frame.size() == out.size() == channels. frame and out may be the same buffer.
  void push(std::span<const double> frame, std::span<double> out);
  void reset();
  int channels() const { return channels_; }
  std::size_t frames_seen() const { return count_; }

 private:
  SavitzkyGolay sg_;
  int channels_;
  std::vector<double> ring_;  // window x channels, ring buffer of the last frames
  std::size_t count_ = 0;     // frames pushed since reset
};

// Filters a feature sequence (frames x 112 float32, row-major, layout of mocap/kinect17.h:
// per feature joint [tx, ty, tz, qx, qy, qz, qw]) channel by channel, in double.
// Quaternions: before filtering, each joint's quaternion track is made sign-continuous over time
// (q_t is replaced by -q_t when its dot product with the previous frame's, already corrected,
// is negative) so that filtering never averages q with -q; after filtering each quaternion is
// renormalised (a filtered quaternion of norm < 1e-9 becomes the identity) and put back on the
// qw >= 0 hemisphere, the feature convention. Positions are filtered as they are.
// Requires in.size() == out.size() == frames * 112 (a multiple of 112); in and out may alias.
void savgol_filter_features(std::span<const float> in, std::span<float> out, int window, int order,
                            SavgolMode mode);

// Streaming causal version of savgol_filter_features: one 112-float frame in, one out. Same
// output as savgol_filter_features(kCausal) over the frames pushed since reset().
class FeatureSavgolStream {
 public:
  FeatureSavgolStream(int window, int order);  // throws std::invalid_argument
  // Requires frame.size() == out.size() == 112. frame and out may be the same buffer.
  void push(std::span<const float> frame, std::span<float> out);
  void reset();

 private:
  SavgolStream stream_;
  std::vector<double> prev_q_;   // 16 x 4, last sign-corrected input quaternions
  std::vector<double> scratch_;  // 112
  bool have_prev_ = false;
};

}  // namespace posemend
