// Optimisers over the model's ONE flat parameter buffer (one vectorised loop, no per-tensor
// state), and learning-rate schedules.
#pragma once

#include <cstdint>
#include <limits>
#include <variant>

#include "nn/tensor.h"

namespace posemend::nn {

using VecRef = Eigen::Ref<Vector>;
using ConstVecRef = Eigen::Ref<const Vector>;

// Adam (Kingma & Ba), in torch's arithmetic:
//   t += 1 (ONCE per step, for the whole buffer)
//   m = beta1 m + (1 - beta1) g;  v = beta2 v + (1 - beta2) g^2
//   p -= lr / (1 - beta1^t) * m / (sqrt(v) / sqrt(1 - beta2^t) + eps)
// weight_decay > 0 makes it AdamW (decoupled): p *= 1 - lr * weight_decay before the update.
struct AdamConfig {
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
  float weight_decay = 0.0f;
};

class Adam {
 public:
  Adam(Index parameter_count, const AdamConfig& config = {});
  // One update of every parameter. params and grads: parameter_count() entries (checked).
  void step(VecRef params, const ConstVecRef& grads, float lr);
  std::int64_t steps() const { return t_; }
  Index parameter_count() const { return m_.size(); }
  const AdamConfig& config() const { return config_; }
  const Vector& first_moment() const { return m_; }   // parameter_count
  const Vector& second_moment() const { return v_; }  // parameter_count
  // Restores the state saved from first_moment(), second_moment() and steps() (checkpoints).
  // Sizes must match parameter_count() (checked).
  void restore(const Vector& first_moment, const Vector& second_moment, std::int64_t steps);

 private:
  AdamConfig config_;
  Vector m_;  // parameter_count
  Vector v_;  // parameter_count
  std::int64_t t_ = 0;
};

// SGD with (heavy-ball, torch-style) momentum: g' = g + weight_decay p (coupled L2);
// u = momentum u + g'; p -= lr u. momentum 0 is plain SGD.
struct SgdConfig {
  float momentum = 0.9f;
  float weight_decay = 0.0f;
};

class Sgd {
 public:
  Sgd(Index parameter_count, const SgdConfig& config = {});
  void step(VecRef params, const ConstVecRef& grads, float lr);
  std::int64_t steps() const { return t_; }
  Index parameter_count() const { return u_.size(); }
  const Vector& momentum_buffer() const { return u_; }  // parameter_count
  // Restores the state saved from momentum_buffer() and steps() (checkpoints).
  void restore(const Vector& momentum_buffer, std::int64_t steps);

 private:
  SgdConfig config_;
  Vector u_;  // parameter_count
  std::int64_t t_ = 0;
};

using Optimizer = std::variant<Adam, Sgd>;
void step(Optimizer& optimizer, VecRef params, const ConstVecRef& grads, float lr);

// ---------------------------------------------------------------------------------------------
// Learning-rate schedules: lr(epoch, last_val_loss), epoch 0-based; last_val_loss is the
// validation loss measured after the previous epoch (NaN when there is none, e.g. epoch 0).

struct ConstantLr {
  float base = 1e-3f;
  float lr(int epoch, double last_val_loss) const;
};

// base * gamma^floor(epoch / every_epochs).
struct StepLr {
  float base = 1e-3f;
  int every_epochs = 10;  // >= 1
  float gamma = 0.5f;
  float lr(int epoch, double last_val_loss) const;
};

// min_lr + (base - min_lr) (1 + cos(pi min(epoch, total_epochs) / total_epochs)) / 2.
struct CosineLr {
  float base = 1e-3f;
  float min_lr = 0.0f;
  int total_epochs = 100;  // >= 1
  float lr(int epoch, double last_val_loss) const;
};

// Stateful: call once per epoch, in order. A finite last_val_loss below best * (1 - threshold)
// is an improvement; after more than `patience` epochs without one the rate is multiplied by
// factor (not below min_lr) and the count restarts (torch's ReduceLROnPlateau, mode "min", rel).
struct PlateauLr {
  float base = 1e-3f;
  int patience = 5;
  float factor = 0.5f;
  float min_lr = 1e-6f;
  float threshold = 1e-4f;
  float lr(int epoch, double last_val_loss);

  float current = std::numeric_limits<float>::quiet_NaN();  // NaN until the first call
  double best = std::numeric_limits<double>::infinity();
  int bad_epochs = 0;
};

using LrSchedule = std::variant<ConstantLr, StepLr, CosineLr, PlateauLr>;
float learning_rate(LrSchedule& schedule, int epoch, double last_val_loss);

}  // namespace posemend::nn
