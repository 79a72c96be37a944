#include "nn/model.h"

#include <algorithm>
#include <random>
#include <utility>

namespace posemend::nn {

namespace {

void need(bool ok, const std::string& field, const std::string& what, Index got) {
  POSEMEND_CHECK(ok, "ModelSpec." + field + ": " + what + ", got " + std::to_string(got));
}

ZScore identity_zscore(Index features, ZScoreDirection direction) {
  ZScore z;
  z.direction = direction;
  z.mean = Vector::Zero(features);
  z.std = Vector::Ones(features);
  return z;
}

Dense dense(Index in, Index out, ActivationSpec act) {
  Dense d;
  d.inputs = in;
  d.outputs = out;
  d.act = act;
  return d;
}

// A conv's sizes: positive, and its Dense the im2col product (kernel * in -> out).
void check_conv(const TemporalConv& c, const std::string& what) {
  POSEMEND_CHECK(c.steps >= 1 && c.in_channels >= 1 && c.out_channels >= 1 && c.kernel >= 1 && c.dilation >= 1,
                 "assemble: " + what + " needs positive steps, channels, kernel and dilation, got " +
                        std::to_string(c.steps) + ", " + std::to_string(c.in_channels) + " -> " +
                        std::to_string(c.out_channels) + ", " + std::to_string(c.kernel) + ", " +
                        std::to_string(c.dilation));
  POSEMEND_CHECK(c.dense.inputs == c.kernel * c.in_channels && c.dense.outputs == c.out_channels,
                 "assemble: " + what + "'s Dense is " + shape_str(c.dense.outputs, c.dense.inputs) + ", expected " +
                        shape_str(c.out_channels, c.kernel * c.in_channels));
  validate(c.dense.act);
}

// The tcn body: input conv (dilation 1), blocks of layers_per_block convs with dilation 2^b,
// the newest step, and the head.
void add_tcn_body(const ModelSpec& spec, std::vector<Layer>& layers) {
  const Index channels = spec.inputs / spec.steps;
  layers.emplace_back(temporal_conv(spec.steps, channels, spec.width, spec.kernel, 1, spec.activation));
  for (Index b = 0; b < spec.blocks; ++b) {
    TemporalBlock block;
    block.steps = spec.steps;
    block.channels = spec.width;
    for (Index i = 0; i < spec.layers_per_block; ++i)
      block.conv.push_back(temporal_conv(spec.steps, spec.width, spec.width, spec.kernel, Index{1} << b, spec.activation));
    layers.emplace_back(std::move(block));
  }
  layers.emplace_back(TakeStep{spec.steps, spec.width, spec.steps - 1});
}

void assign_offsets(Dense& d, Index& next) {
  d.weight_offset = next;
  next += d.outputs * d.inputs;
  d.bias_offset = next;
  next += d.outputs;
}

MatMap view(Vector& buffer, Index rows, Index cols) { return MatMap(buffer.data(), rows, cols); }

void grow(Vector& buffer, Index floats) {
  if (buffer.size() < floats) buffer.resize(floats);
}

}  // namespace

void validate(const ModelSpec& spec) {
  need(spec.inputs >= 1, "inputs", "expected a positive size", spec.inputs);
  need(spec.outputs >= 1, "outputs", "expected a positive size", spec.outputs);
  need(spec.width >= 1, "width", "expected a positive width", spec.width);
  need(spec.steps >= 1 && spec.steps <= 1024, "steps", "expected 1 .. 1024 time steps", spec.steps);
  if (spec.kind == ModelKind::simple) {
    need(spec.blocks >= 1, "blocks", "a simple model needs at least one hidden layer", spec.blocks);
  } else if (spec.kind == ModelKind::tcn) {
    need(spec.inputs % spec.steps == 0, "inputs", "a tcn needs inputs divisible by its " + std::to_string(spec.steps) + " steps",
         spec.inputs);
    need(spec.blocks >= 0 && spec.blocks <= 16, "blocks", "a tcn takes 0 .. 16 residual blocks (dilation 2^block)",
         spec.blocks);
    need(spec.layers_per_block >= 1, "layers_per_block", "expected at least one conv per block", spec.layers_per_block);
    need(spec.kernel >= 1 && spec.kernel <= 64, "kernel", "expected a kernel of 1 .. 64 taps", spec.kernel);
  } else {
    need(spec.blocks >= 0, "blocks", "expected a non-negative number of residual blocks", spec.blocks);
    need(spec.layers_per_block >= 1, "layers_per_block", "expected at least one dense layer per block",
         spec.layers_per_block);
  }
  validate(spec.activation);
}

Index Model::inputs() const { return layers.empty() ? 0 : input_size(layers.front()); }
Index Model::outputs() const { return layers.empty() ? 0 : output_size(layers.back()); }

Model assemble(std::vector<Layer> layers, Init init, std::uint64_t seed) {
  POSEMEND_CHECK(!layers.empty(), "assemble: a model needs at least one layer");
  for (std::size_t i = 0; i + 1 < layers.size(); ++i) {
    POSEMEND_CHECK(output_size(layers[i]) == input_size(layers[i + 1]),
                   "assemble: layer " + std::to_string(i) + " outputs " + std::to_string(output_size(layers[i])) +
                          " features but layer " + std::to_string(i + 1) + " takes " +
                          std::to_string(input_size(layers[i + 1])));
  }
  Index next = 0;
  for (Layer& layer : layers) {
    if (auto* d = std::get_if<Dense>(&layer)) {
      POSEMEND_CHECK(d->inputs >= 1 && d->outputs >= 1,
                     "assemble: Dense is " + shape_str(d->outputs, d->inputs) + ", needs positive sizes");
      validate(d->act);
      assign_offsets(*d, next);
    } else if (auto* r = std::get_if<ResidualBlock>(&layer)) {
      POSEMEND_CHECK(!r->dense.empty(), "assemble: ResidualBlock has no dense layers");
      for (Dense& rd : r->dense) {
        POSEMEND_CHECK(rd.inputs == r->width && rd.outputs == r->width,
                       "assemble: ResidualBlock of width " + std::to_string(r->width) + " holds a Dense " +
                              shape_str(rd.outputs, rd.inputs));
        validate(rd.act);
        assign_offsets(rd, next);
      }
    } else if (auto* c = std::get_if<TemporalConv>(&layer)) {
      check_conv(*c, "TemporalConv");
      assign_offsets(c->dense, next);
    } else if (auto* t = std::get_if<TemporalBlock>(&layer)) {
      POSEMEND_CHECK(!t->conv.empty(), "assemble: TemporalBlock has no convolutions");
      for (TemporalConv& tc : t->conv) {
        POSEMEND_CHECK(tc.steps == t->steps && tc.in_channels == t->channels && tc.out_channels == t->channels,
                       "assemble: TemporalBlock of " + std::to_string(t->channels) + " channels over " +
                              std::to_string(t->steps) + " steps holds a conv " + std::to_string(tc.in_channels) +
                              " -> " + std::to_string(tc.out_channels) + " over " + std::to_string(tc.steps));
        check_conv(tc, "TemporalBlock's conv");
        assign_offsets(tc.dense, next);
      }
    } else if (auto* ts = std::get_if<TakeStep>(&layer)) {
      POSEMEND_CHECK(ts->steps >= 1 && ts->channels >= 1 && ts->step >= 0 && ts->step < ts->steps,
                     "assemble: TakeStep of step " + std::to_string(ts->step) + " of " + std::to_string(ts->steps) +
                            " steps, " + std::to_string(ts->channels) + " channels");
    } else if (auto* a = std::get_if<Activation>(&layer)) {
      validate(a->act);
    } else if (auto* z = std::get_if<ZScore>(&layer)) {
      POSEMEND_CHECK(z->mean.size() >= 1 && z->std.size() == z->mean.size() && (z->std.array() > 0.0f).all(),
                     "assemble: ZScore needs mean and std of one size with std > 0, got " +
                            std::to_string(z->mean.size()) + " and " + std::to_string(z->std.size()));
    }
  }
  Model model;
  model.layers = std::move(layers);
  model.params = Vector::Zero(next);
  model.grads = Vector::Zero(next);
  std::mt19937_64 rng(seed);
  for (const Layer& layer : model.layers) initialise(layer, init, rng, model.params.data());
  return model;
}

Model build_model(const ModelSpec& spec) {
  validate(spec);
  std::vector<Layer> layers;
  if (spec.zscore) layers.emplace_back(identity_zscore(spec.inputs, ZScoreDirection::normalise));
  if (spec.kind == ModelKind::tcn) {
    add_tcn_body(spec, layers);
  } else if (spec.kind == ModelKind::simple) {
    layers.emplace_back(dense(spec.inputs, spec.width, spec.activation));
    for (Index i = 1; i < spec.blocks; ++i) layers.emplace_back(dense(spec.width, spec.width, spec.activation));
  } else {
    layers.emplace_back(dense(spec.inputs, spec.width, spec.activation));
    for (Index b = 0; b < spec.blocks; ++b) {
      ResidualBlock block;
      block.width = spec.width;
      for (Index i = 0; i < spec.layers_per_block; ++i) block.dense.push_back(dense(spec.width, spec.width, spec.activation));
      layers.emplace_back(std::move(block));
    }
  }
  layers.emplace_back(dense(spec.width, spec.outputs, ActivationSpec{ActivationKind::identity, 0.0f}));
  if (spec.zscore) layers.emplace_back(identity_zscore(spec.outputs, ZScoreDirection::denormalise));
  return assemble(std::move(layers), spec.init, spec.seed);
}

void fit_zscore(Model& model, const ConstMatRef& inputs, const ConstMatRef& targets, const ZScoreOptions& options) {
  ZScore* in = model.layers.empty() ? nullptr : std::get_if<ZScore>(&model.layers.front());
  ZScore* out = model.layers.empty() ? nullptr : std::get_if<ZScore>(&model.layers.back());
  POSEMEND_CHECK(in != nullptr && out != nullptr && in != out && in->direction == ZScoreDirection::normalise &&
                        out->direction == ZScoreDirection::denormalise,
                 "fit_zscore: the model has no ZScore input and output layers (build it with zscore = true)");
  POSEMEND_CHECK(inputs.rows() == model.inputs() && targets.rows() == model.outputs() &&
                        inputs.cols() == targets.cols(),
                 "fit_zscore: inputs are " + shape_of(inputs) + " and targets " + shape_of(targets) +
                        ", the model maps " + std::to_string(model.inputs()) + " x N to " +
                        std::to_string(model.outputs()) + " x N");
  fit(*in, inputs, options.min_std);
  fit(*out, targets, options.min_std);
}

Index weight_count(const Model& model) {
  Index n = 0;
  for (const Layer& layer : model.layers) {
    if (const auto* d = std::get_if<Dense>(&layer)) n += d->inputs * d->outputs;
    if (const auto* r = std::get_if<ResidualBlock>(&layer)) {
      for (const Dense& rd : r->dense) n += rd.inputs * rd.outputs;
    }
    if (const auto* c = std::get_if<TemporalConv>(&layer)) n += c->steps * c->dense.inputs * c->dense.outputs;
    if (const auto* t = std::get_if<TemporalBlock>(&layer)) {
      for (const TemporalConv& tc : t->conv) n += tc.steps * tc.dense.inputs * tc.dense.outputs;
    }
  }
  return n;
}

// ---------------------------------------------------------------------------------------------
// Workspace

void Workspace::prepare(const Model& model, Index batch) {
  const std::size_t n = model.layers.size();
  out_.resize(n);
  inner_.resize(n);
  Index scratch = 0;
  Index widest = model.inputs();
  for (std::size_t i = 0; i < n; ++i) {
    const Layer& layer = model.layers[i];
    widest = std::max(widest, output_size(layer));
    grow(out_[i], output_size(layer) * batch);
    grow(inner_[i], std::visit([batch](const auto& l) { return inner_floats(l, batch); }, layer));
    scratch = std::max(scratch, std::visit([batch](const auto& l) { return scratch_floats(l, batch); }, layer));
  }
  grow(scratch_, scratch);
  grow(grad_[0], widest * batch);
  grow(grad_[1], widest * batch);
  batch_ = batch;
  model_ = &model;
}

ConstMatMap Workspace::layer_output(const Model& model, std::size_t i) const {
  POSEMEND_CHECK(i < out_.size() && i < model.layers.size(),
                 "Workspace::layer_output: layer " + std::to_string(i) + " of " + std::to_string(out_.size()));
  return ConstMatMap(out_[i].data(), output_size(model.layers[i]), batch_);
}

ConstVecMap Workspace::layer_inner(const Model& model, std::size_t i) const {
  POSEMEND_CHECK(i < inner_.size() && i < model.layers.size(),
                 "Workspace::layer_inner: layer " + std::to_string(i) + " of " + std::to_string(inner_.size()));
  const Index n = std::visit([this](const auto& l) { return inner_floats(l, batch_); }, model.layers[i]);
  return ConstVecMap(inner_[i].data(), n);
}

MatMap Workspace::loss_gradient(const Model& model) {
  grow(loss_grad_, model.outputs() * batch_);
  return MatMap(loss_grad_.data(), model.outputs(), batch_);
}

// ---------------------------------------------------------------------------------------------
// Forward / backward

ConstMatMap forward(const Model& model, const ConstMatRef& input, Workspace& ws) {
  POSEMEND_CHECK(!model.layers.empty(), "forward: the model has no layers");
  POSEMEND_CHECK(input.rows() == model.inputs() && input.cols() >= 1,
                 "forward: input is " + shape_of(input) + ", the model expects " +
                        std::to_string(model.inputs()) + " x batch (batch >= 1)");
  const Index batch = input.cols();
  ws.prepare(model, batch);
  const float* params = model.params.data();
  for (std::size_t i = 0; i < model.layers.size(); ++i) {
    const Layer& layer = model.layers[i];
    MatMap y = view(ws.out_[i], output_size(layer), batch);
    float* inner = ws.inner_[i].data();
    if (i == 0) {
      std::visit([&](const auto& l) { forward(l, params, input, y, inner); }, layer);
    } else {
      const ConstMatMap x(ws.out_[i - 1].data(), input_size(layer), batch);
      std::visit([&](const auto& l) { forward(l, params, x, y, inner); }, layer);
    }
  }
  return ConstMatMap(ws.out_.back().data(), model.outputs(), batch);
}

void backward(const Model& model, const ConstMatRef& input, const ConstMatRef& dloss_doutput, Workspace& ws,
              Eigen::Ref<Vector> grads, Matrix* d_input, ParamGrad grad_mode) {
  const Index batch = ws.batch_;
  POSEMEND_CHECK(ws.model_ == &model && ws.out_.size() == model.layers.size() && batch >= 1,
                 "backward: the workspace does not hold a forward pass of this model");
  POSEMEND_CHECK(input.rows() == model.inputs() && input.cols() == batch,
                 "backward: input is " + shape_of(input) + ", the forward pass was " +
                        shape_str(model.inputs(), batch));
  POSEMEND_CHECK(dloss_doutput.rows() == model.outputs() && dloss_doutput.cols() == batch,
                 "backward: dloss_doutput is " + shape_of(dloss_doutput) + ", the output is " +
                        shape_str(model.outputs(), batch));
  POSEMEND_CHECK(grads.size() == model.parameter_count(),
                 "backward: gradient buffer has " + std::to_string(grads.size()) + " entries, the model " +
                        std::to_string(model.parameter_count()) + " parameters");
  if (d_input != nullptr) {
    POSEMEND_CHECK(d_input->rows() == model.inputs() && d_input->cols() == batch,
                   "backward: d_input is " + shape_of(*d_input) + ", the input is " + shape_of(input));
  }
  // Below the first layer with parameters no gradient is needed unless d_input is wanted.
  std::size_t first_param = model.layers.size();
  for (std::size_t i = 0; i < model.layers.size(); ++i) {
    if (parameter_count(model.layers[i]) > 0) {
      first_param = i;
      break;
    }
  }
  const std::size_t stop = d_input != nullptr ? 0 : std::min(first_param, model.layers.size() - 1);
  const float* params = model.params.data();
  float* g = grads.data();
  int cur = 0;
  view(ws.grad_[cur], model.outputs(), batch) = dloss_doutput;
  for (std::size_t i = model.layers.size(); i-- > stop;) {
    const Layer& layer = model.layers[i];
    const Index in = input_size(layer);
    const ConstMatMap y(ws.out_[i].data(), output_size(layer), batch);
    MatMap dy = view(ws.grad_[cur], output_size(layer), batch);
    const float* inner = ws.inner_[i].data();
    float* scratch = ws.scratch_.data();
    const ConstMatRef x = i == 0 ? input : ConstMatRef(ConstMatMap(ws.out_[i - 1].data(), in, batch));
    if (i == 0) {
      if (d_input != nullptr) {
        std::visit([&](const auto& l) {
          backward(l, params, x, y, inner, dy, g, *d_input, InputGrad::accumulate, scratch, grad_mode);
        }, layer);
      } else {
        MatMap none(nullptr, 0, 0);
        std::visit([&](const auto& l) { backward(l, params, x, y, inner, dy, g, none, InputGrad::skip, scratch, grad_mode); },
                   layer);
      }
    } else {
      const InputGrad mode = i > stop ? InputGrad::assign : InputGrad::skip;
      MatMap dx = view(ws.grad_[1 - cur], in, batch);
      std::visit([&](const auto& l) { backward(l, params, x, y, inner, dy, g, dx, mode, scratch, grad_mode); }, layer);
      cur = 1 - cur;
    }
  }
}

void backward(Model& model, const ConstMatRef& input, const ConstMatRef& dloss_doutput, Workspace& ws,
              Matrix* d_input, ParamGrad grad_mode) {
  backward(model, input, dloss_doutput, ws, Eigen::Ref<Vector>(model.grads), d_input, grad_mode);
}

}  // namespace posemend::nn
