#include "nn/layers.h"

#include <algorithm>
#include <cmath>

#include "nn/kernels.h"
#include "nn/parallel.h"

namespace posemend::nn {

namespace {

using detail::parallel_for;
using detail::worth_threads;

// Elementwise passes run over blocks of rows so that a reduction over the batch (the bias
// gradient) is done by one thread per row, always in column order: the result does not depend on
// the thread count. 512 rows = 2 KiB contiguous per column: long enough for the hardware
// prefetcher (64-row blocks, 4 cache lines per column, made these passes ~2x slower), and a
// 1,000-wide layer still splits in two for two threads.
constexpr Index kRowBlock = 512;

Index row_blocks(Index rows) { return (rows + kRowBlock - 1) / kRowBlock; }

template <class F>
void for_row_blocks(Index rows, Index cols, const F& f) {
  parallel_for(row_blocks(rows), worth_threads(rows * cols), [&](Index block) {
    const Index r0 = block * kRowBlock;
    f(r0, std::min(kRowBlock, rows - r0));
  });
}

ConstMatMap weights(const Dense& l, const float* params) {
  return ConstMatMap(params + l.weight_offset, l.outputs, l.inputs);
}

// yc = act(z), elementwise (z may read yc).
template <class In, class Out>
void apply_activation(const ActivationSpec& act, const In& z, Out& yc) {
  const float alpha = act.alpha;
  switch (act.kind) {
    case ActivationKind::identity:
      yc = z;
      break;
    case ActivationKind::relu:
      yc = z.cwiseMax(0.0f);
      break;
    case ActivationKind::leaky_relu:
      yc = (z > 0.0f).select(z, alpha * z);
      break;
    case ActivationKind::elu:
      yc = (z > 0.0f).select(z, alpha * z.expm1());
      break;
  }
}

// The path's kernel for act (nn/kernels.h), or false for elu (Eigen's expm1 below).
bool simple_act(const ActivationSpec& act, detail::SimpleAct& out) {
  switch (act.kind) {
    case ActivationKind::identity:
      out = detail::SimpleAct::identity;
      return true;
    case ActivationKind::relu:
      out = detail::SimpleAct::relu;
      return true;
    case ActivationKind::leaky_relu:
      out = detail::SimpleAct::leaky_relu;
      return true;
    case ActivationKind::elu:
      return false;
  }
  return false;
}

// y = act(y + b) in one pass (b == nullptr: y = act(y)). identity/relu/leaky_relu run the
// dispatched kernel, which gives the same bits on every path (nn/elementwise.inc); elu keeps
// Eigen's vectorised expm1.
void bias_activation(MatRef y, const float* b, const ActivationSpec& act) {
  const Index cols = y.cols();
  detail::SimpleAct simple{};
  const bool dispatched = simple_act(act, simple);
  const auto kernel = detail::kernels().bias_act;
  for_row_blocks(y.rows(), cols, [&](Index r0, Index nr) {
    for (Index j = 0; j < cols; ++j) {
      if (dispatched) {
        kernel(simple, act.alpha, y.col(j).data() + r0, b != nullptr ? b + r0 : nullptr, nr);
        continue;
      }
      auto yc = y.col(j).segment(r0, nr).array();
      if (b != nullptr) {
        const ConstVecMap bb(b + r0, nr);
        apply_activation(act, yc + bb.array(), yc);
      } else {
        apply_activation(act, yc, yc);
      }
    }
  });
}

// dst = src * act'(.) where the derivative is read from the activation's output y; if db is
// given, db = sum over the batch of dst (assigned), summed in column order by the thread that owns
// the row block. src and dst may be the same view. Dispatched like bias_activation.
void activation_grad(const ActivationSpec& act, const ConstMatRef& y, const ConstMatRef& src, MatRef dst,
                     float* db) {
  const Index cols = y.cols();
  const float alpha = act.alpha;
  detail::SimpleAct simple{};
  const bool dispatched = simple_act(act, simple);
  const auto kernel = detail::kernels().act_grad;
  for_row_blocks(y.rows(), cols, [&](Index r0, Index nr) {
    if (db != nullptr) VecMap(db + r0, nr).setZero();
    for (Index j = 0; j < cols; ++j) {
      if (dispatched) {
        kernel(simple, alpha, y.col(j).data() + r0, src.col(j).data() + r0, dst.col(j).data() + r0,
               db != nullptr ? db + r0 : nullptr, nr);
        continue;
      }
      const auto yc = y.col(j).segment(r0, nr).array();
      const auto sc = src.col(j).segment(r0, nr).array();
      auto dc = dst.col(j).segment(r0, nr).array();
      dc = (yc > 0.0f).select(sc, (yc + alpha) * sc);  // elu
      // The bias gradient in the same pass, while the column is in L1 (same order: column j).
      if (db != nullptr) VecMap(db + r0, nr) += dst.col(j).segment(r0, nr);
    }
  });
}

// Dense backward with the incoming gradient read from src and the pre-activation gradient
// written to delta (may alias src).
void dense_backward(const Dense& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
                    const ConstMatRef& src, MatRef delta, float* grads, MatRef dx, InputGrad mode) {
  activation_grad(l.act, y, src, delta, grads + l.bias_offset);
  MatMap dw(grads + l.weight_offset, l.outputs, l.inputs);
  gemm(false, true, 1.0f, delta, x, 0.0f, dw);
  if (mode != InputGrad::skip) {
    gemm(true, false, 1.0f, weights(l, params), delta, mode == InputGrad::accumulate ? 1.0f : 0.0f, dx);
  }
}

void check_io(const char* what, Index in, Index out, const ConstMatRef& x, const ConstMatRef& y) {
  POSEMEND_NN_CHECK(x.rows() == in && y.rows() == out && x.cols() == y.cols(),
                    std::string(what) + ": input is " + shape_of(x) + " and output " + shape_of(y) + ", expected " +
                        std::to_string(in) + " x batch and " + std::to_string(out) + " x batch");
}

void check_dx(const char* what, const ConstMatRef& x, const ConstMatRef& dx, InputGrad mode) {
  POSEMEND_NN_CHECK(mode == InputGrad::skip || (dx.rows() == x.rows() && dx.cols() == x.cols()),
                    std::string(what) + ": input gradient is " + shape_of(dx) + ", input is " + shape_of(x));
}

// out = a + b (assign) or out += a + b... kept tiny: out (+)= a.
void add_into(MatRef out, const ConstMatRef& a, bool accumulate) {
  const Index cols = out.cols();
  parallel_for(cols, worth_threads(out.size()), [&](Index j) {
    if (accumulate) {
      out.col(j) += a.col(j);
    } else {
      out.col(j) = a.col(j);
    }
  });
}

}  // namespace

// ---------------------------------------------------------------------------------------------

std::string to_string(ActivationKind kind) {
  switch (kind) {
    case ActivationKind::identity:
      return "identity";
    case ActivationKind::relu:
      return "relu";
    case ActivationKind::leaky_relu:
      return "leaky_relu";
    case ActivationKind::elu:
      return "elu";
  }
  return "?";
}

void validate(const ActivationSpec& spec) {
  if (spec.kind == ActivationKind::leaky_relu) {
    POSEMEND_NN_CHECK(spec.alpha >= 0.0f && spec.alpha < 1.0f,
                      "leaky_relu slope must be in [0, 1), got " + std::to_string(spec.alpha));
  }
  if (spec.kind == ActivationKind::elu) {
    POSEMEND_NN_CHECK(spec.alpha > 0.0f, "elu alpha must be > 0, got " + std::to_string(spec.alpha));
  }
}

Index input_size(const Layer& layer) {
  return std::visit(
      [](const auto& l) -> Index {
        using L = std::decay_t<decltype(l)>;
        if constexpr (std::is_same_v<L, ZScore>) return l.mean.size();
        if constexpr (std::is_same_v<L, Dense>) return l.inputs;
        if constexpr (std::is_same_v<L, Activation>) return l.size;
        if constexpr (std::is_same_v<L, ResidualBlock>) return l.width;
      },
      layer);
}

Index output_size(const Layer& layer) {
  return std::visit(
      [](const auto& l) -> Index {
        using L = std::decay_t<decltype(l)>;
        if constexpr (std::is_same_v<L, ZScore>) return l.mean.size();
        if constexpr (std::is_same_v<L, Dense>) return l.outputs;
        if constexpr (std::is_same_v<L, Activation>) return l.size;
        if constexpr (std::is_same_v<L, ResidualBlock>) return l.width;
      },
      layer);
}

Index parameter_count(const Layer& layer) {
  return std::visit(
      [](const auto& l) -> Index {
        using L = std::decay_t<decltype(l)>;
        if constexpr (std::is_same_v<L, Dense>) {
          return l.parameter_count();
        } else if constexpr (std::is_same_v<L, ResidualBlock>) {
          Index n = 0;
          for (const Dense& d : l.dense) n += d.parameter_count();
          return n;
        } else {
          return 0;
        }
      },
      layer);
}

namespace {

// A float uniform in [-1, 1) from the top 24 bits of one 64-bit draw (exact, portable).
float uniform_pm1(std::mt19937_64& rng) {
  const auto top = static_cast<std::uint32_t>(rng() >> 40);
  return static_cast<float>(top) * (2.0f / 16777216.0f) - 1.0f;
}

void initialise_dense(const Dense& d, Init init, std::mt19937_64& rng, float* params) {
  const double fan = init == Init::he ? static_cast<double>(d.inputs) : static_cast<double>(d.inputs + d.outputs);
  const auto limit = static_cast<float>(std::sqrt(6.0 / fan));
  float* w = params + d.weight_offset;
  for (Index i = 0; i < d.outputs * d.inputs; ++i) w[i] = limit * uniform_pm1(rng);
  std::fill(params + d.bias_offset, params + d.bias_offset + d.outputs, 0.0f);
}

}  // namespace

void initialise(const Layer& layer, Init init, std::mt19937_64& rng, float* params) {
  if (const auto* d = std::get_if<Dense>(&layer)) initialise_dense(*d, init, rng, params);
  if (const auto* r = std::get_if<ResidualBlock>(&layer)) {
    for (const Dense& d : r->dense) initialise_dense(d, init, rng, params);
  }
}

void fit(ZScore& z, const ConstMatRef& data, float min_std) {
  POSEMEND_NN_CHECK(data.cols() >= 1, "ZScore fit: data is " + shape_of(data) + ", needs at least one sample");
  POSEMEND_NN_CHECK(z.mean.size() == 0 || z.mean.size() == data.rows(),
                    "ZScore fit: data is " + shape_of(data) + ", layer has " + std::to_string(z.mean.size()) +
                        " features");
  POSEMEND_NN_CHECK(min_std > 0.0f, "ZScore fit: min_std must be > 0, got " + std::to_string(min_std));
  const Index f = data.rows();
  const Index n = data.cols();
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(f);
  for (Index j = 0; j < n; ++j) mean += data.col(j).cast<double>();
  mean /= static_cast<double>(n);
  Eigen::VectorXd var = Eigen::VectorXd::Zero(f);
  for (Index j = 0; j < n; ++j) var += (data.col(j).cast<double>() - mean).array().square().matrix();
  var /= static_cast<double>(n);
  z.mean = mean.cast<float>();
  z.std = var.array().sqrt().max(static_cast<double>(min_std)).cast<float>().matrix();
}

// ---------------------------------------------------------------------------------------------
// Sizes

Index inner_floats(const ZScore&, Index) { return 0; }
Index inner_floats(const Dense&, Index) { return 0; }
Index inner_floats(const Activation&, Index) { return 0; }
Index inner_floats(const ResidualBlock& l, Index batch) { return static_cast<Index>(l.dense.size()) * l.width * batch; }
Index scratch_floats(const ZScore&, Index) { return 0; }
Index scratch_floats(const Dense&, Index) { return 0; }
Index scratch_floats(const Activation&, Index) { return 0; }
Index scratch_floats(const ResidualBlock& l, Index batch) { return 2 * l.width * batch; }

// ---------------------------------------------------------------------------------------------
// ZScore

void forward(const ZScore& l, const float*, const ConstMatRef& x, MatRef y, float*) {
  check_io("ZScore forward", l.mean.size(), l.mean.size(), x, y);
  const Index cols = x.cols();
  const bool norm = l.direction == ZScoreDirection::normalise;
  parallel_for(cols, worth_threads(x.size()), [&](Index j) {
    if (norm) {
      y.col(j).array() = (x.col(j).array() - l.mean.array()) / l.std.array();
    } else {
      y.col(j).array() = x.col(j).array() * l.std.array() + l.mean.array();
    }
  });
}

void backward(const ZScore& l, const float*, const ConstMatRef& x, const ConstMatRef& y, const float*, MatRef dy,
              float*, MatRef dx, InputGrad mode, float*) {
  check_io("ZScore backward", l.mean.size(), l.mean.size(), x, y);
  check_dx("ZScore backward", x, dx, mode);
  if (mode == InputGrad::skip) return;
  const Index cols = x.cols();
  const bool norm = l.direction == ZScoreDirection::normalise;
  const bool acc = mode == InputGrad::accumulate;
  parallel_for(cols, worth_threads(x.size()), [&](Index j) {
    if (norm) {
      if (acc) {
        dx.col(j).array() += dy.col(j).array() / l.std.array();
      } else {
        dx.col(j).array() = dy.col(j).array() / l.std.array();
      }
    } else {
      if (acc) {
        dx.col(j).array() += dy.col(j).array() * l.std.array();
      } else {
        dx.col(j).array() = dy.col(j).array() * l.std.array();
      }
    }
  });
}

// ---------------------------------------------------------------------------------------------
// Dense

void forward(const Dense& l, const float* params, const ConstMatRef& x, MatRef y, float*) {
  check_io("Dense forward", l.inputs, l.outputs, x, y);
  gemm(false, false, 1.0f, weights(l, params), x, 0.0f, y);
  bias_activation(y, params + l.bias_offset, l.act);
}

void backward(const Dense& l, const float* params, const ConstMatRef& x, const ConstMatRef& y, const float*,
              MatRef dy, float* grads, MatRef dx, InputGrad mode, float*) {
  check_io("Dense backward", l.inputs, l.outputs, x, y);
  check_io("Dense backward (gradient)", l.inputs, l.outputs, x, dy);
  check_dx("Dense backward", x, dx, mode);
  dense_backward(l, params, x, y, dy, dy, grads, dx, mode);
}

// ---------------------------------------------------------------------------------------------
// Activation

void forward(const Activation& l, const float*, const ConstMatRef& x, MatRef y, float*) {
  check_io("Activation forward", l.size, l.size, x, y);
  y = x;
  bias_activation(y, nullptr, l.act);
}

void backward(const Activation& l, const float*, const ConstMatRef& x, const ConstMatRef& y, const float*,
              MatRef dy, float*, MatRef dx, InputGrad mode, float*) {
  check_io("Activation backward", l.size, l.size, x, y);
  check_dx("Activation backward", x, dx, mode);
  if (mode == InputGrad::skip) return;
  if (mode == InputGrad::assign) {
    activation_grad(l.act, y, dy, dx, nullptr);
  } else {
    activation_grad(l.act, y, dy, dy, nullptr);
    add_into(dx, dy, true);
  }
}

// ---------------------------------------------------------------------------------------------
// ResidualBlock

void forward(const ResidualBlock& l, const float* params, const ConstMatRef& x, MatRef y, float* inner) {
  check_io("ResidualBlock forward", l.width, l.width, x, y);
  POSEMEND_NN_CHECK(!l.dense.empty(), "ResidualBlock has no dense layers");
  const Index batch = x.cols();
  for (std::size_t i = 0; i < l.dense.size(); ++i) {
    MatMap out(inner + static_cast<Index>(i) * l.width * batch, l.width, batch);
    if (i == 0) {
      forward(l.dense[i], params, x, out, nullptr);
    } else {
      const ConstMatMap in(inner + static_cast<Index>(i - 1) * l.width * batch, l.width, batch);
      forward(l.dense[i], params, in, out, nullptr);
    }
  }
  const ConstMatMap last(inner + static_cast<Index>(l.dense.size() - 1) * l.width * batch, l.width, batch);
  parallel_for(batch, worth_threads(y.size()), [&](Index j) { y.col(j) = x.col(j) + last.col(j); });
}

void backward(const ResidualBlock& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch) {
  check_io("ResidualBlock backward", l.width, l.width, x, y);
  check_io("ResidualBlock backward (gradient)", l.width, l.width, x, dy);
  check_dx("ResidualBlock backward", x, dx, mode);
  const Index batch = x.cols();
  const Index wb = l.width * batch;
  const auto k = static_cast<Index>(l.dense.size());
  auto inner_out = [&](Index i) { return ConstMatMap(inner + i * wb, l.width, batch); };
  MatMap s[2] = {MatMap(scratch, l.width, batch), MatMap(scratch + wb, l.width, batch)};
  // dy stays intact for the skip connection; the chain through the dense layers ping-pongs
  // between the two scratch buffers: s[cur] holds dL/d(output of dense i).
  int cur = 0;
  for (Index i = k - 1; i >= 0; --i) {
    const Dense& d = l.dense[static_cast<std::size_t>(i)];
    const ConstMatRef src = i == k - 1 ? ConstMatRef(dy) : ConstMatRef(s[cur]);
    if (i > 0) {
      dense_backward(d, params, inner_out(i - 1), inner_out(i), src, s[cur], grads, s[1 - cur], InputGrad::assign);
      cur = 1 - cur;
    } else {
      if (mode == InputGrad::skip) {
        dense_backward(d, params, x, inner_out(0), src, s[cur], grads, dx, InputGrad::skip);
      } else {
        add_into(dx, dy, mode == InputGrad::accumulate);
        dense_backward(d, params, x, inner_out(0), src, s[cur], grads, dx, InputGrad::accumulate);
      }
    }
  }
}

}  // namespace posemend::nn
