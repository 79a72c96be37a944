#include "nn/optim.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "nn/parallel.h"

#ifdef __AVX512F__
#include <immintrin.h>
#endif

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
  POSEMEND_NN_CHECK(params.size() == n && grads.size() == n,
                    std::string(what) + ": optimiser holds " + std::to_string(n) + " parameters, got " +
                        std::to_string(params.size()) + " parameters and " + std::to_string(grads.size()) +
                        " gradients");
}

#ifdef __AVX512F__
struct AdamCoefficients {
  float b1, c1, b2, c2, eps, step_size, inv_sqrt_bc2, decay;
};

// One pass over n parameters: m, v, p are each read and written once (the Eigen form above makes
// three passes and runs at about half the speed; the update is memory-bound). The arithmetic is
// the same IEEE operations in the same order for every element (exact sqrt and division, no
// approximate reciprocals), so results do not depend on the CPU model.
void adam_update_avx512(Index n, float* p, const float* g, float* m, float* v, const AdamCoefficients& k) {
  const __m512 b1 = _mm512_set1_ps(k.b1), c1 = _mm512_set1_ps(k.c1), b2 = _mm512_set1_ps(k.b2),
               c2 = _mm512_set1_ps(k.c2), eps = _mm512_set1_ps(k.eps), step = _mm512_set1_ps(k.step_size),
               bc2 = _mm512_set1_ps(k.inv_sqrt_bc2), decay = _mm512_set1_ps(k.decay);
  const bool decoupled = k.decay != 1.0f;
  for (Index i = 0; i < n; i += 16) {
    const __mmask16 lanes =
        n - i >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << (n - i)) - 1u);
    const __m512 gv = _mm512_maskz_loadu_ps(lanes, g + i);
    __m512 pv = _mm512_maskz_loadu_ps(lanes, p + i);
    __m512 mv = _mm512_maskz_loadu_ps(lanes, m + i);
    __m512 vv = _mm512_maskz_loadu_ps(lanes, v + i);
    if (decoupled) pv = _mm512_mul_ps(pv, decay);
    mv = _mm512_fmadd_ps(b1, mv, _mm512_mul_ps(c1, gv));
    vv = _mm512_fmadd_ps(b2, vv, _mm512_mul_ps(_mm512_mul_ps(c2, gv), gv));
    const __m512 denom = _mm512_fmadd_ps(_mm512_sqrt_ps(vv), bc2, eps);
    pv = _mm512_sub_ps(pv, _mm512_div_ps(_mm512_mul_ps(step, mv), denom));
    _mm512_mask_storeu_ps(m + i, lanes, mv);
    _mm512_mask_storeu_ps(v + i, lanes, vv);
    _mm512_mask_storeu_ps(p + i, lanes, pv);
  }
}
#endif

}  // namespace

Adam::Adam(Index parameter_count, const AdamConfig& config)
    : config_(config), m_(Vector::Zero(parameter_count)), v_(Vector::Zero(parameter_count)) {
  POSEMEND_NN_CHECK(config.beta1 >= 0.0f && config.beta1 < 1.0f && config.beta2 >= 0.0f && config.beta2 < 1.0f &&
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
  for_chunks(m_.size(), [&](Index s, Index n) {
#ifdef __AVX512F__
    adam_update_avx512(n, params.data() + s, grads.data() + s, m_.data() + s, v_.data() + s,
                       {b1, c1, b2, c2, eps, step_size, inv_sqrt_bc2, decoupled ? decay : 1.0f});
#else
    auto p = params.segment(s, n).array();
    const auto g = grads.segment(s, n).array();
    auto m = m_.segment(s, n).array();
    auto v = v_.segment(s, n).array();
    if (decoupled) p *= decay;
    m = b1 * m + c1 * g;
    v = b2 * v + c2 * g.square();
    p -= step_size * m / (v.sqrt() * inv_sqrt_bc2 + eps);
#endif
  });
}

void Adam::restore(const Vector& first_moment, const Vector& second_moment, std::int64_t steps) {
  POSEMEND_NN_CHECK(first_moment.size() == m_.size() && second_moment.size() == v_.size() && steps >= 0,
                    "Adam state does not fit: " + std::to_string(first_moment.size()) + " moments for " +
                        std::to_string(m_.size()) + " parameters");
  m_ = first_moment;
  v_ = second_moment;
  t_ = steps;
}

void Sgd::restore(const Vector& momentum_buffer, std::int64_t steps) {
  POSEMEND_NN_CHECK(momentum_buffer.size() == u_.size() && steps >= 0,
                    "SGD state does not fit: " + std::to_string(momentum_buffer.size()) + " values for " +
                        std::to_string(u_.size()) + " parameters");
  u_ = momentum_buffer;
  t_ = steps;
}

Sgd::Sgd(Index parameter_count, const SgdConfig& config) : config_(config), u_(Vector::Zero(parameter_count)) {
  POSEMEND_NN_CHECK(config.momentum >= 0.0f && config.weight_decay >= 0.0f,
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
  POSEMEND_NN_CHECK(every_epochs >= 1, "StepLr: every_epochs must be >= 1, got " + std::to_string(every_epochs));
  const int k = std::max(epoch, 0) / every_epochs;
  return static_cast<float>(static_cast<double>(base) * std::pow(static_cast<double>(gamma), k));
}

float CosineLr::lr(int epoch, double) const {
  POSEMEND_NN_CHECK(total_epochs >= 1, "CosineLr: total_epochs must be >= 1, got " + std::to_string(total_epochs));
  const double e = std::clamp(epoch, 0, total_epochs);
  const double c = 0.5 * (1.0 + std::cos(std::numbers::pi * e / total_epochs));
  return static_cast<float>(static_cast<double>(min_lr) + static_cast<double>(base - min_lr) * c);
}

float PlateauLr::lr(int, double last_val_loss) {
  POSEMEND_NN_CHECK(patience >= 0 && factor > 0.0f && factor < 1.0f,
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
