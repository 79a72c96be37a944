#include "nn/optim.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "nn/kernels.h"
#include "nn/parallel.h"

namespace posemend::nn {

namespace {

// Elementwise updates run over fixed chunks: each parameter is updated by exactly one thread
// with the same arithmetic, so the result is the same for any thread count.
constexpr Index kChunk = 16384;

template <class F>
void for_chunks(Index n, const F& f) {
  const Index chunks = (n + kChunk - 1) / kChunk;
  detail::parallel_for(chunks, detail::worth_threads(n), [&](Index c) {
    const Index start = c * kChunk;
    f(start, std::min(kChunk, n - start));
  });
}

void check_sizes(const char* what, Index n, const VecRef& params, const ConstVecRef& grads) {
  POSEMEND_CHECK(params.size() == n && grads.size() == n,
                 std::string(what) + ": optimiser holds " + std::to_string(n) + " parameters, got " +
                        std::to_string(params.size()) + " parameters and " + std::to_string(grads.size()) +
                        " gradients");
}

}  // namespace

Adam::Adam(Index parameter_count, const AdamConfig& config)
    : config_(config), m_(Vector::Zero(parameter_count)), v_(Vector::Zero(parameter_count)) {
  POSEMEND_CHECK(config.beta1 >= 0.0f && config.beta1 < 1.0f && config.beta2 >= 0.0f && config.beta2 < 1.0f &&
                        config.eps > 0.0f && config.weight_decay >= 0.0f,
                 "Adam: betas must be in [0, 1), eps > 0 and weight_decay >= 0");
}

void Adam::step(VecRef params, const ConstVecRef& grads, float lr) {
  check_sizes("Adam::step", m_.size(), params, grads);
  ++t_;  // once per step for the whole buffer
  const double t = static_cast<double>(t_);
  const auto step_size = static_cast<float>(static_cast<double>(lr) / (1.0 - std::pow(static_cast<double>(config_.beta1), t)));
  const auto inv_sqrt_bc2 =
      static_cast<float>(1.0 / std::sqrt(1.0 - std::pow(static_cast<double>(config_.beta2), t)));
  const float b1 = config_.beta1, b2 = config_.beta2, eps = config_.eps;
  const float c1 = 1.0f - b1, c2 = 1.0f - b2;
  const float decay = 1.0f - lr * config_.weight_decay;
  const bool decoupled = config_.weight_decay > 0.0f;
  // One pass over each chunk with the path's kernel (nn/kernels.h): every path does the same IEEE
  // operations per element, so the weights do not depend on the CPU's vector width.
  const detail::AdamCoefficients k{b1, c1, b2, c2, eps, step_size, inv_sqrt_bc2, decay, decoupled};
  const auto adam = detail::kernels().adam;
  for_chunks(m_.size(), [&](Index s, Index n) {
    adam(n, params.data() + s, grads.data() + s, m_.data() + s, v_.data() + s, k);
  });
}

void Adam::restore(const Vector& first_moment, const Vector& second_moment, std::int64_t steps) {
  POSEMEND_CHECK(first_moment.size() == m_.size() && second_moment.size() == v_.size() && steps >= 0,
                 "Adam state does not fit: " + std::to_string(first_moment.size()) + " moments for " +
                        std::to_string(m_.size()) + " parameters");
  m_ = first_moment;
  v_ = second_moment;
  t_ = steps;
}

void Sgd::restore(const Vector& momentum_buffer, std::int64_t steps) {
  POSEMEND_CHECK(momentum_buffer.size() == u_.size() && steps >= 0,
                 "SGD state does not fit: " + std::to_string(momentum_buffer.size()) + " values for " +
                        std::to_string(u_.size()) + " parameters");
  u_ = momentum_buffer;
  t_ = steps;
}

Sgd::Sgd(Index parameter_count, const SgdConfig& config) : config_(config), u_(Vector::Zero(parameter_count)) {
  POSEMEND_CHECK(config.momentum >= 0.0f && config.weight_decay >= 0.0f,
                 "Sgd: momentum and weight_decay must be >= 0");
}

void Sgd::step(VecRef params, const ConstVecRef& grads, float lr) {
  check_sizes("Sgd::step", u_.size(), params, grads);
  ++t_;
  const float mu = config_.momentum, wd = config_.weight_decay;
  for_chunks(u_.size(), [&](Index s, Index n) {
    auto p = params.segment(s, n).array();
    const auto g = grads.segment(s, n).array();
    auto u = u_.segment(s, n).array();
    if (wd > 0.0f) {
      u = mu * u + (g + wd * p);
    } else {
      u = mu * u + g;
    }
    p -= lr * u;
  });
}

void step(Optimizer& optimizer, VecRef params, const ConstVecRef& grads, float lr) {
  std::visit([&](auto& o) { o.step(params, grads, lr); }, optimizer);
}

// ---------------------------------------------------------------------------------------------

float ConstantLr::lr(int, double) const { return base; }

float StepLr::lr(int epoch, double) const {
  POSEMEND_CHECK(every_epochs >= 1, "StepLr: every_epochs must be >= 1, got " + std::to_string(every_epochs));
  const int k = std::max(epoch, 0) / every_epochs;
  return static_cast<float>(static_cast<double>(base) * std::pow(static_cast<double>(gamma), k));
}

float CosineLr::lr(int epoch, double) const {
  POSEMEND_CHECK(total_epochs >= 1, "CosineLr: total_epochs must be >= 1, got " + std::to_string(total_epochs));
  const double e = std::clamp(epoch, 0, total_epochs);
  const double c = 0.5 * (1.0 + std::cos(std::numbers::pi * e / total_epochs));
  return static_cast<float>(static_cast<double>(min_lr) + static_cast<double>(base - min_lr) * c);
}

float PlateauLr::lr(int, double last_val_loss) {
  POSEMEND_CHECK(patience >= 0 && factor > 0.0f && factor < 1.0f,
                 "PlateauLr: patience must be >= 0 and factor in (0, 1)");
  if (std::isnan(current)) current = base;
  if (std::isfinite(last_val_loss)) {
    if (last_val_loss < best * (1.0 - static_cast<double>(threshold))) {
      best = last_val_loss;
      bad_epochs = 0;
    } else if (++bad_epochs > patience) {
      current = std::max(current * factor, min_lr);
      bad_epochs = 0;
    }
  }
  return current;
}

float learning_rate(LrSchedule& schedule, int epoch, double last_val_loss) {
  return std::visit([&](auto& s) { return s.lr(epoch, last_val_loss); }, schedule);
}

}  // namespace posemend::nn
