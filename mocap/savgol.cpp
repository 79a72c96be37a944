#include "mocap/savgol.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/error.h"
#include "mocap/kinect17.h"
#include "mocap/limits.h"

namespace posemend {

namespace {

constexpr int kQuatOffset = 3;  // qx qy qz qw follow tx ty tz in each joint's 7 features

// sum_k w[k] * in[(first + k) * stride], accumulated in order (deterministic).
// Every output of every path (filter, filter_channels, SavgolStream::push) is this sum over the
// same weights in the same order, each product and each sum rounded on its own: this file is
// compiled with -ffp-contract=off (mocap/CMakeLists.txt), without which the compiler fuses the
// strided paths' multiply-adds into FMAs but vectorises the contiguous path's products into
// plain multiplies. So all paths give the same bits, on every x86-64 and with or without
// -march=native (tests/test_savgol.cpp, Savgol.ChannelsAndStreamAgreeWithSingleChannel).
double dot_strided(const double* w, std::size_t count, const double* in, std::size_t first,
                   std::size_t stride) {
  double acc = 0.0;
  for (std::size_t k = 0; k < count; ++k) acc += w[k] * in[(first + k) * stride];
  return acc;
}

}  // namespace

void validate_savgol(long window, long order) {
  if (window < kMinSavgolWindow || window % 2 == 0) {
    throw std::invalid_argument("Savitzky-Golay: window length must be odd and >= " + std::to_string(kMinSavgolWindow) + ", got " +
                                std::to_string(window));
  }
  if (window > limits::kMaxSavgolWindow) {
    // The weights table holds window^2 doubles: a hostile window would allocate terabytes.
    throw std::invalid_argument("Savitzky-Golay: window length " + std::to_string(window) + " is not plausible, expected at most " +
                                std::to_string(limits::kMaxSavgolWindow) + " samples");
  }
  if (order < 0 || order >= window) {
    throw std::invalid_argument("Savitzky-Golay: polynomial order must be in [0, window - 1] = [0, " +
                                std::to_string(window - 1) + "], got " + std::to_string(order));
  }
}

std::vector<double> savgol_weights(int window_samples, int order, double eval_position) {
  if (window_samples < 1 || order < 0 || order >= window_samples) {
    throw std::invalid_argument("Savitzky-Golay weights: need 0 <= order < samples, got order " +
                                std::to_string(order) + " for " + std::to_string(window_samples) +
                                " samples");
  }
  const int p = order + 1;
  // Positions centred on the window and scaled to [-1, 1]; the fit itself is unchanged.
  const double centre = 0.5 * (window_samples - 1);
  const double scale = std::max(centre, 1.0);
  // The basis is Chebyshev polynomials T_0..T_order rather than monomials: the same space of
  // polynomials (so the same fit) with a far better conditioned design matrix.
  auto basis = [p](double x, auto&& row) {
    double t_prev = 1.0, t = x;
    row(0) = 1.0;
    if (p > 1) row(1) = x;
    for (int j = 2; j < p; ++j) {
      const double t_next = 2.0 * x * t - t_prev;
      t_prev = t;
      t = t_next;
      row(j) = t;
    }
  };
  Eigen::MatrixXd v(window_samples, p);
  for (int k = 0; k < window_samples; ++k) {
    basis((k - centre) / scale, [&v, k](int j) -> double& { return v(k, j); });
  }
  Eigen::VectorXd at(p);
  basis((eval_position - centre) / scale, [&at](int j) -> double& { return at(j); });
  // V = Q1 R, least-squares coefficients a = R^-1 Q1^T y, value at t = at^T a = (Q1 R^-T at)^T y.
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(v);
  const Eigen::MatrixXd r = qr.matrixQR().topLeftCorner(p, p).triangularView<Eigen::Upper>();
  const Eigen::VectorXd z = r.transpose().triangularView<Eigen::Lower>().solve(at);
  const Eigen::MatrixXd q1 = qr.householderQ() * Eigen::MatrixXd::Identity(window_samples, p);
  const Eigen::VectorXd w = q1 * z;
  return std::vector<double>(w.data(), w.data() + w.size());
}

std::vector<double> savgol_coefficients(int window, int order) {
  validate_savgol(window, order);
  return savgol_weights(window, order, 0.5 * (window - 1));
}

SavitzkyGolay::SavitzkyGolay(int window, int order) : window_(window), order_(order) {
  validate_savgol(window, order);
  const std::size_t m = static_cast<std::size_t>(window);
  at_.resize(m * m);
  for (int j = 0; j < window; ++j) {
    const std::vector<double> w = savgol_weights(window, order, j);
    std::copy(w.begin(), w.end(), at_.begin() + static_cast<std::ptrdiff_t>(j * m));
  }
  causal_start_.resize(m);
  for (int c = 1; c < window; ++c) {
    causal_start_[static_cast<std::size_t>(c)] = savgol_weights(c, std::min(order, c - 1), c - 1);
  }
}

namespace {

// One channel read with a stride (so that multi-channel series need no copies).
void filter_strided(const SavitzkyGolay& sg, const std::vector<double>& at,
                    const std::vector<std::vector<double>>& causal_start, const double* in,
                    double* out, std::size_t n, std::size_t stride, SavgolMode mode) {
  if (n == 0) return;
  const std::size_t m = static_cast<std::size_t>(sg.window());
  const std::size_t h = m / 2;
  if (mode == SavgolMode::kCausal) {
    for (std::size_t i = 0; i < n; ++i) {
      if (i + 1 < m) {
        const std::vector<double>& w = causal_start[i + 1];
        out[i * stride] = dot_strided(w.data(), w.size(), in, 0, stride);
      } else {
        out[i * stride] = dot_strided(&at[(m - 1) * m], m, in, i + 1 - m, stride);
      }
    }
    return;
  }
  if (n < m) {
    // Shorter than one window: one polynomial through everything that exists.
    const int count = static_cast<int>(n);
    const int order = std::min(sg.order(), count - 1);
    for (std::size_t i = 0; i < n; ++i) {
      const std::vector<double> w = savgol_weights(count, order, static_cast<double>(i));
      out[i * stride] = dot_strided(w.data(), n, in, 0, stride);
    }
    return;
  }
  for (std::size_t i = 0; i < h; ++i) out[i * stride] = dot_strided(&at[i * m], m, in, 0, stride);
  for (std::size_t i = h; i + h < n; ++i) {
    out[i * stride] = dot_strided(&at[h * m], m, in, i - h, stride);
  }
  for (std::size_t i = n - h; i < n; ++i) {
    const std::size_t j = i - (n - m);  // position inside the last window
    out[i * stride] = dot_strided(&at[j * m], m, in, n - m, stride);
  }
}

}  // namespace

void SavitzkyGolay::filter(std::span<const double> in, std::span<double> out, SavgolMode mode) const {
  POSEMEND_CHECK(in.size() == out.size(), "savgol filter: input and output sizes differ");
  filter_strided(*this, at_, causal_start_, in.data(), out.data(), in.size(), 1, mode);
}

void SavitzkyGolay::filter_channels(std::span<const double> in, std::span<double> out, int channels,
                                    SavgolMode mode) const {
  POSEMEND_CHECK(channels >= 1, "savgol filter: channels must be >= 1");
  const std::size_t c = static_cast<std::size_t>(channels);
  POSEMEND_CHECK(in.size() == out.size() && in.size() % c == 0,
                 "savgol filter: sizes must be equal and a multiple of the channel count");
  const std::size_t frames = in.size() / c;
  for (std::size_t ch = 0; ch < c; ++ch) {
    filter_strided(*this, at_, causal_start_, in.data() + ch, out.data() + ch, frames, c, mode);
  }
}

void savgol_filter(std::span<const double> in, std::span<double> out, int window, int order,
                   SavgolMode mode) {
  SavitzkyGolay(window, order).filter(in, out, mode);
}

void savgol_filter_channels(std::span<const double> in, std::span<double> out, int channels,
                            int window, int order, SavgolMode mode) {
  SavitzkyGolay(window, order).filter_channels(in, out, channels, mode);
}

SavgolStream::SavgolStream(int window, int order, int channels)
    : sg_(window, order), channels_(channels) {
  if (channels < 1) {
    throw std::invalid_argument("Savitzky-Golay stream: channels must be >= 1, got " +
                                std::to_string(channels));
  }
  ring_.assign(static_cast<std::size_t>(window) * static_cast<std::size_t>(channels), 0.0);
}

void SavgolStream::push(std::span<const double> frame, std::span<double> out) {
  const std::size_t c = static_cast<std::size_t>(channels_);
  POSEMEND_CHECK(frame.size() == c && out.size() == c, "savgol stream: frame size != channels");
  const std::size_t m = static_cast<std::size_t>(sg_.window());
  // Store first: frame and out may be the same buffer.
  std::copy(frame.begin(), frame.end(), ring_.begin() + static_cast<std::ptrdiff_t>((count_ % m) * c));
  ++count_;
  const std::size_t have = std::min(count_, m);
  const std::size_t oldest = count_ - have;
  const double* w = have < m ? sg_.causal_start_[have].data() : &sg_.at_[(m - 1) * m];
  for (std::size_t ch = 0; ch < c; ++ch) {
    double acc = 0.0;
    for (std::size_t k = 0; k < have; ++k) acc += w[k] * ring_[((oldest + k) % m) * c + ch];
    out[ch] = acc;
  }
}

void SavgolStream::reset() {
  count_ = 0;
  std::fill(ring_.begin(), ring_.end(), 0.0);
}

namespace {

constexpr std::size_t kF = static_cast<std::size_t>(kFeatureCount);
constexpr std::size_t kJ = static_cast<std::size_t>(kFeatureJointCount);
constexpr std::size_t kPerJoint = static_cast<std::size_t>(kFeaturesPerJoint);

// Flips the quaternions of `frame` (112 doubles) in place where needed to stay within 90
// degrees (dot >= 0) of `prev` (16 x 4); then stores them into prev.
void make_sign_continuous(double* frame, double* prev, bool have_prev) {
  for (std::size_t j = 0; j < kJ; ++j) {
    double* q = frame + j * kPerJoint + kQuatOffset;
    double* p = prev + j * 4;
    if (have_prev) {
      const double d = q[0] * p[0] + q[1] * p[1] + q[2] * p[2] + q[3] * p[3];
      if (d < 0.0) {
        for (int k = 0; k < 4; ++k) q[k] = -q[k];
      }
    }
    for (int k = 0; k < 4; ++k) p[k] = q[k];
  }
}

// Renormalises each filtered quaternion and puts it on qw >= 0; writes the frame as float.
void finish_frame(const double* frame, float* out) {
  for (std::size_t j = 0; j < kJ; ++j) {
    const double* src = frame + j * kPerJoint;
    float* dst = out + j * kPerJoint;
    for (std::size_t k = 0; k < 3; ++k) dst[k] = static_cast<float>(src[k]);
    double q[4] = {src[3], src[4], src[5], src[6]};
    const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (norm < 1e-9) {
      q[0] = q[1] = q[2] = 0.0;
      q[3] = 1.0;
    } else {
      const double s = (q[3] < 0.0 ? -1.0 : 1.0) / norm;
      for (double& v : q) v *= s;
    }
    for (std::size_t k = 0; k < 4; ++k) dst[3 + k] = static_cast<float>(q[k]);
  }
}

}  // namespace

void savgol_filter_features(std::span<const float> in, std::span<float> out, int window, int order,
                            SavgolMode mode) {
  const SavitzkyGolay sg(window, order);
  POSEMEND_CHECK(in.size() == out.size() && in.size() % kF == 0,
                 "savgol features: sizes must be equal and a multiple of 112");
  const std::size_t frames = in.size() / kF;
  std::vector<double> src(in.begin(), in.end());
  std::vector<double> prev(kJ * 4, 0.0);
  for (std::size_t f = 0; f < frames; ++f) make_sign_continuous(&src[f * kF], prev.data(), f > 0);
  std::vector<double> dst(src.size());
  sg.filter_channels(src, dst, kFeatureCount, mode);
  for (std::size_t f = 0; f < frames; ++f) finish_frame(&dst[f * kF], out.data() + f * kF);
}

FeatureSavgolStream::FeatureSavgolStream(int window, int order)
    : stream_(window, order, kFeatureCount), prev_q_(kJ * 4, 0.0), scratch_(kF, 0.0) {}

void FeatureSavgolStream::push(std::span<const float> frame, std::span<float> out) {
  POSEMEND_CHECK(frame.size() == kF && out.size() == kF, "feature savgol stream: frame must hold 112 floats");
  std::copy(frame.begin(), frame.end(), scratch_.begin());
  make_sign_continuous(scratch_.data(), prev_q_.data(), have_prev_);
  have_prev_ = true;
  stream_.push(scratch_, scratch_);
  finish_frame(scratch_.data(), out.data());
}

void FeatureSavgolStream::reset() {
  stream_.reset();
  have_prev_ = false;
  std::fill(prev_q_.begin(), prev_q_.end(), 0.0);
}

}  // namespace posemend
