#include "nn/loss.h"

#include <cmath>
#include <vector>

#include "nn/parallel.h"

namespace posemend::nn {

std::string to_string(LossKind kind) {
  switch (kind) {
    case LossKind::mae:
      return "mae";
    case LossKind::mse:
      return "mse";
    case LossKind::huber:
      return "huber";
  }
  return "?";
}

namespace {

void check(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target) {
  POSEMEND_CHECK(prediction.rows() == target.rows() && prediction.cols() == target.cols() && prediction.size() > 0,
                 "loss: prediction is " + shape_of(prediction) + " but target is " + shape_of(target));
  POSEMEND_CHECK(spec.feature_weights.size() == 0 || spec.feature_weights.size() == prediction.rows(),
                 "loss: " + std::to_string(spec.feature_weights.size()) + " feature weights for " +
                        std::to_string(prediction.rows()) + " output features");
  POSEMEND_CHECK(spec.kind != LossKind::huber || spec.huber_delta > 0.0f,
                 "loss: huber delta must be > 0, got " + std::to_string(spec.huber_delta));
}

// One column: its loss sum (double, rows in order) and, WithGrad, its gradient. Templated on
// the kind and the weighting so that the inner loop has no branches on them.
template <LossKind Kind, bool Weighted, bool WithGrad>
double column_loss(const LossSpec& spec, const ConstMatRef& p, const ConstMatRef& t, MatRef* grad, Index j,
                   float inv_n) {
  const Index rows = p.rows();
  const float delta = spec.huber_delta;
  const float* pj = p.col(j).data();
  const float* tj = t.col(j).data();
  float* gj = WithGrad ? grad->col(j).data() : nullptr;
  double column = 0.0;
  for (Index i = 0; i < rows; ++i) {
    const float e = pj[i] - tj[i];
    const float w = Weighted ? spec.feature_weights[i] : 1.0f;
    const float ae = std::fabs(e);
    float value = 0.0f;
    float d = 0.0f;
    if constexpr (Kind == LossKind::mae) {
      value = ae;
      // sign(e) (0 for 0 and NaN) without a branch: the nested ?: compiled to two jumps on the
      // sign of the error, which a training batch makes random, and the mispredictions made this
      // loop ~0.6 ms of a 1024-sample paper-network step (perf, 2026-12-24). Same values.
      d = static_cast<float>(static_cast<int>(e > 0.0f) - static_cast<int>(e < 0.0f));
    } else if constexpr (Kind == LossKind::mse) {
      value = e * e;
      d = 2.0f * e;
    } else {
      if (ae <= delta) {
        value = 0.5f * e * e;
        d = e;
      } else {
        value = delta * (ae - 0.5f * delta);
        d = e > 0.0f ? delta : -delta;
      }
    }
    column += static_cast<double>(w * value);
    if constexpr (WithGrad) gj[i] = w * d * inv_n;
  }
  return column;
}

// The sum of the entry losses added to `sum` (column sums in column order) and, if grad is
// non-null, the gradient of the mean over n entries.
template <LossKind Kind, bool Weighted, bool WithGrad>
double run_kind(const LossSpec& spec, const ConstMatRef& p, const ConstMatRef& t, MatRef* grad, double n, double sum) {
  const Index cols = p.cols();
  const auto inv_n = static_cast<float>(1.0 / n);
  // Columns in parallel, each summed by one unit; the column sums are added in column order, so
  // the value does not depend on the thread count.
  std::vector<double> sums(static_cast<std::size_t>(cols));
  detail::parallel_for(cols, detail::worth_threads(p.size()), [&](Index j) {
    sums[static_cast<std::size_t>(j)] = column_loss<Kind, Weighted, WithGrad>(spec, p, t, grad, j, inv_n);
  });
  double total = sum;
  for (const double c : sums) total += c;
  return total;
}

// run_kind for spec's kind and weighting.
template <bool WithGrad>
double run(const LossSpec& spec, const ConstMatRef& p, const ConstMatRef& t, MatRef* grad, double n, double sum) {
  const bool weighted = spec.feature_weights.size() > 0;
  switch (spec.kind) {
    case LossKind::mae:
      return weighted ? run_kind<LossKind::mae, true, WithGrad>(spec, p, t, grad, n, sum)
                      : run_kind<LossKind::mae, false, WithGrad>(spec, p, t, grad, n, sum);
    case LossKind::mse:
      return weighted ? run_kind<LossKind::mse, true, WithGrad>(spec, p, t, grad, n, sum)
                      : run_kind<LossKind::mse, false, WithGrad>(spec, p, t, grad, n, sum);
    case LossKind::huber:
      break;
  }
  return weighted ? run_kind<LossKind::huber, true, WithGrad>(spec, p, t, grad, n, sum)
                  : run_kind<LossKind::huber, false, WithGrad>(spec, p, t, grad, n, sum);
}

}  // namespace

double loss_slice(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target, MatRef dloss_dprediction,
                  Index total_columns, double running_sum) {
  check(spec, prediction, target);
  POSEMEND_CHECK(dloss_dprediction.rows() == prediction.rows() && dloss_dprediction.cols() == prediction.cols(),
                 "loss: gradient is " + shape_of(dloss_dprediction) + " but prediction is " + shape_of(prediction));
  POSEMEND_CHECK(total_columns >= prediction.cols(), "loss: a slice of " + std::to_string(prediction.cols()) +
                                                         " columns of a batch of " + std::to_string(total_columns));
  const double n = static_cast<double>(prediction.rows()) * static_cast<double>(total_columns);
  return run<true>(spec, prediction, target, &dloss_dprediction, n, running_sum);
}

double loss(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target, MatRef dloss_dprediction) {
  const double sum = loss_slice(spec, prediction, target, dloss_dprediction, prediction.cols(), 0.0);
  return sum / (static_cast<double>(prediction.rows()) * static_cast<double>(prediction.cols()));
}

double loss_value(const LossSpec& spec, const ConstMatRef& prediction, const ConstMatRef& target) {
  check(spec, prediction, target);
  const auto n = static_cast<double>(prediction.size());
  return run<false>(spec, prediction, target, nullptr, n, 0.0) / n;
}

}  // namespace posemend::nn
