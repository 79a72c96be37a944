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
// the thread count, nor on the blocking (each element, and each row's sum, sees the same
// operations in the same order). With threads, blocks of 512 rows = 2 KiB contiguous per column:
// long enough for the hardware prefetcher (64-row blocks, 4 cache lines per column, made these
// passes ~2x slower), and a 1,000-wide layer still splits in two for two threads. On one thread
// the block is every row, so each column is one contiguous run and the pass one stream per
// matrix: a relu gradient pass over 1000 x 1024 from memory took 0.65 ms against 0.84 ms in
// 512-row blocks (Zen 5, medians of 9; README "Batch 1024 on one thread, session 15").
constexpr Index kRowBlock = 512;

template <class F>
void for_row_blocks(Index rows, Index cols, const F& f) {
  const bool parallel = worth_threads(rows * cols) && detail::available_threads() > 1;
  const Index block = parallel ? kRowBlock : std::max<Index>(rows, 1);
  parallel_for((rows + block - 1) / block, parallel, [&](Index b) {
    const Index r0 = b * block;
    f(r0, std::min(block, rows - r0));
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
// given, db = sum over the batch of dst (assigned, or added to db's content with add_db), summed
// in column order by the thread that owns the row block, so that a sum continued from an earlier
// slice's is the sum over both. src and dst may be the same view. Dispatched like bias_activation.
void activation_grad(const ActivationSpec& act, const ConstMatRef& y, const ConstMatRef& src, MatRef dst,
                     float* db, bool add_db = false) {
  const Index cols = y.cols();
  const float alpha = act.alpha;
  detail::SimpleAct simple{};
  const bool dispatched = simple_act(act, simple);
  const auto kernel = detail::kernels().act_grad;
  for_row_blocks(y.rows(), cols, [&](Index r0, Index nr) {
    if (db != nullptr && !add_db) VecMap(db + r0, nr).setZero();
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
                    const ConstMatRef& src, MatRef delta, float* grads, MatRef dx, InputGrad mode,
                    ParamGrad grad_mode) {
  const bool add = grad_mode == ParamGrad::accumulate;
  activation_grad(l.act, y, src, delta, grads + l.bias_offset, add);
  MatMap dw(grads + l.weight_offset, l.outputs, l.inputs);
  gemm(false, true, 1.0f, delta, x, add ? 1.0f : 0.0f, dw);
  if (mode != InputGrad::skip) {
    gemm(true, false, 1.0f, weights(l, params), delta, mode == InputGrad::accumulate ? 1.0f : 0.0f, dx);
  }
}

void check_io(const char* what, Index in, Index out, const ConstMatRef& x, const ConstMatRef& y) {
  POSEMEND_CHECK(x.rows() == in && y.rows() == out && x.cols() == y.cols(),
                 std::string(what) + ": input is " + shape_of(x) + " and output " + shape_of(y) + ", expected " +
                        std::to_string(in) + " x batch and " + std::to_string(out) + " x batch");
}

void check_dx(const char* what, const ConstMatRef& x, const ConstMatRef& dx, InputGrad mode) {
  POSEMEND_CHECK(mode == InputGrad::skip || (dx.rows() == x.rows() && dx.cols() == x.cols()),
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
    POSEMEND_CHECK(spec.alpha >= 0.0f && spec.alpha < 1.0f,
                   "leaky_relu slope must be in [0, 1), got " + std::to_string(spec.alpha));
  }
  if (spec.kind == ActivationKind::elu) {
    POSEMEND_CHECK(spec.alpha > 0.0f, "elu alpha must be > 0, got " + std::to_string(spec.alpha));
  }
}

namespace {

// The input and the output size of a layer, each layer kind's pair in one place.
struct LayerSizes {
  Index in, out;
};

LayerSizes layer_sizes(const Layer& layer) {
  return std::visit(
      [](const auto& l) -> LayerSizes {
        using L = std::decay_t<decltype(l)>;
        if constexpr (std::is_same_v<L, ZScore>) return {l.mean.size(), l.mean.size()};
        if constexpr (std::is_same_v<L, Dense>) return {l.inputs, l.outputs};
        if constexpr (std::is_same_v<L, Activation>) return {l.size, l.size};
        if constexpr (std::is_same_v<L, ResidualBlock>) return {l.width, l.width};
        if constexpr (std::is_same_v<L, TemporalConv>) return {l.steps * l.in_channels, l.steps * l.out_channels};
        if constexpr (std::is_same_v<L, TemporalBlock>) return {l.steps * l.channels, l.steps * l.channels};
        if constexpr (std::is_same_v<L, TakeStep>) return {l.steps * l.channels, l.channels};
      },
      layer);
}

}  // namespace

Index input_size(const Layer& layer) { return layer_sizes(layer).in; }

Index output_size(const Layer& layer) { return layer_sizes(layer).out; }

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
        } else if constexpr (std::is_same_v<L, TemporalConv>) {
          return l.dense.parameter_count();
        } else if constexpr (std::is_same_v<L, TemporalBlock>) {
          Index n = 0;
          for (const TemporalConv& c : l.conv) n += c.dense.parameter_count();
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
  if (const auto* c = std::get_if<TemporalConv>(&layer)) initialise_dense(c->dense, init, rng, params);
  if (const auto* t = std::get_if<TemporalBlock>(&layer)) {
    for (const TemporalConv& c : t->conv) initialise_dense(c.dense, init, rng, params);
  }
}

void fit(ZScore& z, const ConstMatRef& data, float min_std) {
  POSEMEND_CHECK(data.cols() >= 1, "ZScore fit: data is " + shape_of(data) + ", needs at least one sample");
  POSEMEND_CHECK(z.mean.size() == 0 || z.mean.size() == data.rows(),
                 "ZScore fit: data is " + shape_of(data) + ", layer has " + std::to_string(z.mean.size()) +
                        " features");
  POSEMEND_CHECK(min_std > 0.0f, "ZScore fit: min_std must be > 0, got " + std::to_string(min_std));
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
Index inner_floats(const TemporalConv& l, Index batch) { return l.kernel * l.in_channels * l.steps * batch; }
Index inner_floats(const TemporalBlock& l, Index batch) {
  Index n = 0;
  for (const TemporalConv& c : l.conv) n += l.steps * l.channels * batch + inner_floats(c, batch);
  return n;
}
Index inner_floats(const TakeStep&, Index) { return 0; }
Index scratch_floats(const TemporalConv& l, Index batch) { return l.kernel * l.in_channels * l.steps * batch; }
Index scratch_floats(const TemporalBlock& l, Index batch) {
  Index conv = 0;
  for (const TemporalConv& c : l.conv) conv = std::max(conv, scratch_floats(c, batch));
  return 2 * l.steps * l.channels * batch + conv;
}
Index scratch_floats(const TakeStep&, Index) { return 0; }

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
              float*, MatRef dx, InputGrad mode, float*, ParamGrad) {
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
              MatRef dy, float* grads, MatRef dx, InputGrad mode, float*, ParamGrad grad_mode) {
  check_io("Dense backward", l.inputs, l.outputs, x, y);
  check_io("Dense backward (gradient)", l.inputs, l.outputs, x, dy);
  check_dx("Dense backward", x, dx, mode);
  dense_backward(l, params, x, y, dy, dy, grads, dx, mode, grad_mode);
}

// ---------------------------------------------------------------------------------------------
// Activation

void forward(const Activation& l, const float*, const ConstMatRef& x, MatRef y, float*) {
  check_io("Activation forward", l.size, l.size, x, y);
  y = x;
  bias_activation(y, nullptr, l.act);
}

void backward(const Activation& l, const float*, const ConstMatRef& x, const ConstMatRef& y, const float*,
              MatRef dy, float*, MatRef dx, InputGrad mode, float*, ParamGrad) {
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
  POSEMEND_CHECK(!l.dense.empty(), "ResidualBlock has no dense layers");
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
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch, ParamGrad grad_mode) {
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
      dense_backward(d, params, inner_out(i - 1), inner_out(i), src, s[cur], grads, s[1 - cur], InputGrad::assign,
                       grad_mode);
      cur = 1 - cur;
    } else {
      if (mode == InputGrad::skip) {
        dense_backward(d, params, x, inner_out(0), src, s[cur], grads, dx, InputGrad::skip, grad_mode);
      } else {
        add_into(dx, dy, mode == InputGrad::accumulate);
        dense_backward(d, params, x, inner_out(0), src, s[cur], grads, dx, InputGrad::accumulate, grad_mode);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// TemporalConv

namespace {

void check_contiguous(const char* what, const ConstMatRef& m) {
  POSEMEND_CHECK(m.outerStride() == m.rows() || m.cols() <= 1,
                 std::string(what) + ": needs a contiguous matrix, got " + shape_of(m) + " with outer stride " +
                        std::to_string(m.outerStride()));
}

// The source step of tap i at step t, or -1 in the zero padding.
Index tap_source(const TemporalConv& l, Index t, Index i) { return t - (l.kernel - 1 - i) * l.dilation; }

// cols (kernel * in x steps * batch): column (b, t) holds x's steps t - (kernel - 1 - i) * dilation,
// i = 0 .. kernel - 1, each in_channels long, zeros in the padding.
void im2col(const TemporalConv& l, const ConstMatRef& x, float* cols) {
  const Index in = l.in_channels;
  parallel_for(x.cols(), worth_threads(x.size() * l.kernel), [&](Index b) {
    const float* xb = x.col(b).data();
    for (Index t = 0; t < l.steps; ++t) {
      float* dst = cols + (b * l.steps + t) * l.kernel * in;
      for (Index i = 0; i < l.kernel; ++i, dst += in) {
        const Index s = tap_source(l, t, i);
        if (s < 0) {
          std::fill(dst, dst + in, 0.0f);
        } else {
          std::copy(xb + s * in, xb + (s + 1) * in, dst);
        }
      }
    }
  });
}

// dx (+)= the sum over taps of dcols, scattered back to the source steps (each column by one
// thread, taps in a fixed order).
void col2im(const TemporalConv& l, const float* dcols, MatRef dx, bool accumulate) {
  const Index in = l.in_channels;
  parallel_for(dx.cols(), worth_threads(dx.size() * l.kernel), [&](Index b) {
    float* db = dx.col(b).data();
    if (!accumulate) std::fill(db, db + l.steps * in, 0.0f);
    for (Index t = 0; t < l.steps; ++t) {
      const float* src = dcols + (b * l.steps + t) * l.kernel * in;
      for (Index i = 0; i < l.kernel; ++i, src += in) {
        const Index s = tap_source(l, t, i);
        if (s < 0) continue;
        float* d = db + s * in;
        for (Index c = 0; c < in; ++c) d[c] += src[c];
      }
    }
  });
}

void check_conv(const char* what, const TemporalConv& l, const ConstMatRef& x, const ConstMatRef& y) {
  check_io(what, l.steps * l.in_channels, l.steps * l.out_channels, x, y);
  POSEMEND_CHECK(l.dense.inputs == l.kernel * l.in_channels && l.dense.outputs == l.out_channels,
                 std::string(what) + ": its Dense is " + shape_str(l.dense.outputs, l.dense.inputs) + ", expected " +
                        shape_str(l.out_channels, l.kernel * l.in_channels));
  check_contiguous(what, y);
}

// The conv's backward with the incoming gradient in src (steps * out x batch, contiguous) and
// delta (same shape, may alias src) as the pre-activation gradient; dcols is the scratch.
void conv_backward(const TemporalConv& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
                   const float* inner, const ConstMatRef& src, MatRef delta, float* grads, MatRef dx, InputGrad mode,
                   float* dcols, ParamGrad grad_mode) {
  const Index cols = l.steps * x.cols();
  const Index rows = l.kernel * l.in_channels;
  const ConstMatMap col_in(inner, rows, cols);
  const ConstMatMap yv(y.data(), l.out_channels, cols);
  const ConstMatMap sv(src.data(), l.out_channels, cols);
  MatMap dv(delta.data(), l.out_channels, cols);
  MatMap dcv(dcols, rows, cols);
  dense_backward(l.dense, params, col_in, yv, sv, dv, grads, dcv, mode == InputGrad::skip ? InputGrad::skip : InputGrad::assign,
                 grad_mode);
  if (mode != InputGrad::skip) col2im(l, dcols, dx, mode == InputGrad::accumulate);
}

}  // namespace

TemporalConv temporal_conv(Index steps, Index in_channels, Index out_channels, Index kernel, Index dilation,
                           ActivationSpec act) {
  TemporalConv c;
  c.steps = steps;
  c.in_channels = in_channels;
  c.out_channels = out_channels;
  c.kernel = kernel;
  c.dilation = dilation;
  c.dense.inputs = kernel * in_channels;
  c.dense.outputs = out_channels;
  c.dense.act = act;
  return c;
}

void forward(const TemporalConv& l, const float* params, const ConstMatRef& x, MatRef y, float* inner) {
  check_conv("TemporalConv forward", l, x, y);
  im2col(l, x, inner);
  const Index cols = l.steps * x.cols();
  const ConstMatMap col_in(inner, l.kernel * l.in_channels, cols);
  MatMap yv(y.data(), l.out_channels, cols);
  forward(l.dense, params, col_in, yv, nullptr);
}

void backward(const TemporalConv& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch, ParamGrad grad_mode) {
  check_conv("TemporalConv backward", l, x, y);
  check_io("TemporalConv backward (gradient)", l.steps * l.in_channels, l.steps * l.out_channels, x, dy);
  check_contiguous("TemporalConv backward (gradient)", dy);
  check_dx("TemporalConv backward", x, dx, mode);
  conv_backward(l, params, x, y, inner, dy, dy, grads, dx, mode, scratch, grad_mode);
}

// ---------------------------------------------------------------------------------------------
// TemporalBlock: the ResidualBlock's structure over convs. inner holds, per conv i, its output
// (steps * channels x batch) then its im2col matrix.

namespace {

struct BlockInner {
  const TemporalBlock& l;
  float* inner;
  Index batch;
  Index offset(std::size_t i) const {
    Index o = 0;
    for (std::size_t j = 0; j < i; ++j) o += l.steps * l.channels * batch + inner_floats(l.conv[j], batch);
    return o;
  }
  MatMap out(std::size_t i) const { return MatMap(inner + offset(i), l.steps * l.channels, batch); }
  float* cols(std::size_t i) const { return inner + offset(i) + l.steps * l.channels * batch; }
};

void check_block(const char* what, const TemporalBlock& l, const ConstMatRef& x, const ConstMatRef& y) {
  check_io(what, l.steps * l.channels, l.steps * l.channels, x, y);
  POSEMEND_CHECK(!l.conv.empty(), std::string(what) + ": the block has no convolutions");
  for (const TemporalConv& c : l.conv) {
    POSEMEND_CHECK(c.steps == l.steps && c.in_channels == l.channels && c.out_channels == l.channels,
                   std::string(what) + ": a block of " + std::to_string(l.channels) + " channels over " +
                          std::to_string(l.steps) + " steps holds a conv " + std::to_string(c.in_channels) + " -> " +
                          std::to_string(c.out_channels) + " over " + std::to_string(c.steps));
  }
}

}  // namespace

void forward(const TemporalBlock& l, const float* params, const ConstMatRef& x, MatRef y, float* inner) {
  check_block("TemporalBlock forward", l, x, y);
  const Index batch = x.cols();
  const BlockInner in{l, inner, batch};
  for (std::size_t i = 0; i < l.conv.size(); ++i) {
    MatMap out = in.out(i);
    if (i == 0) {
      forward(l.conv[i], params, x, out, in.cols(i));
    } else {
      forward(l.conv[i], params, in.out(i - 1), out, in.cols(i));
    }
  }
  const MatMap last = in.out(l.conv.size() - 1);
  parallel_for(batch, worth_threads(y.size()), [&](Index j) { y.col(j) = x.col(j) + last.col(j); });
}

void backward(const TemporalBlock& l, const float* params, const ConstMatRef& x, const ConstMatRef& y,
              const float* inner, MatRef dy, float* grads, MatRef dx, InputGrad mode, float* scratch, ParamGrad grad_mode) {
  check_block("TemporalBlock backward", l, x, y);
  check_io("TemporalBlock backward (gradient)", l.steps * l.channels, l.steps * l.channels, x, dy);
  check_contiguous("TemporalBlock backward (gradient)", dy);
  check_dx("TemporalBlock backward", x, dx, mode);
  const Index batch = x.cols();
  const Index rows = l.steps * l.channels;
  const BlockInner in{l, const_cast<float*>(inner), batch};
  MatMap s[2] = {MatMap(scratch, rows, batch), MatMap(scratch + rows * batch, rows, batch)};
  float* dcols = scratch + 2 * rows * batch;
  // As ResidualBlock: dy stays intact for the skip; s[cur] holds dL/d(output of conv i).
  int cur = 0;
  const auto k = static_cast<Index>(l.conv.size());
  for (Index i = k - 1; i >= 0; --i) {
    const auto ui = static_cast<std::size_t>(i);
    const TemporalConv& c = l.conv[ui];
    const ConstMatRef src = i == k - 1 ? ConstMatRef(dy) : ConstMatRef(s[cur]);
    if (i > 0) {
      conv_backward(c, params, in.out(ui - 1), in.out(ui), in.cols(ui), src, s[cur], grads, s[1 - cur], InputGrad::assign,
                    dcols, grad_mode);
      cur = 1 - cur;
    } else if (mode == InputGrad::skip) {
      conv_backward(c, params, x, in.out(0), in.cols(0), src, s[cur], grads, dx, InputGrad::skip, dcols, grad_mode);
    } else {
      add_into(dx, dy, mode == InputGrad::accumulate);
      conv_backward(c, params, x, in.out(0), in.cols(0), src, s[cur], grads, dx, InputGrad::accumulate, dcols,
                    grad_mode);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// TakeStep

namespace {
void check_take(const char* what, const TakeStep& l, const ConstMatRef& x, const ConstMatRef& y) {
  check_io(what, l.steps * l.channels, l.channels, x, y);
  POSEMEND_CHECK(l.step >= 0 && l.step < l.steps,
                 std::string(what) + ": step " + std::to_string(l.step) + " of " + std::to_string(l.steps));
}
}  // namespace

void forward(const TakeStep& l, const float*, const ConstMatRef& x, MatRef y, float*) {
  check_take("TakeStep forward", l, x, y);
  y = x.middleRows(l.step * l.channels, l.channels);
}

void backward(const TakeStep& l, const float*, const ConstMatRef& x, const ConstMatRef& y, const float*, MatRef dy,
              float*, MatRef dx, InputGrad mode, float*, ParamGrad) {
  check_take("TakeStep backward", l, x, y);
  check_dx("TakeStep backward", x, dx, mode);
  if (mode == InputGrad::skip) return;
  if (mode == InputGrad::assign) {
    dx.setZero();
    dx.middleRows(l.step * l.channels, l.channels) = dy;
  } else {
    dx.middleRows(l.step * l.channels, l.channels) += dy;
  }
}

}  // namespace posemend::nn
