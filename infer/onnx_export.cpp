#include "infer/onnx_export.h"

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <variant>
#include <vector>

#include "core/error.h"
#include "core/text.h"
#include "infer/formulation.h"
#include "mocap/kinect17.h"

namespace posemend {

namespace {

// ---------------------------------------------------------------------------------------------
// Protobuf wire format: only what ONNX needs. A message is built into its own buffer and then
// embedded length-delimited into its parent (sizes are small enough that the copies are cheap
// next to the weights, which are written once, as raw bytes).

class Message {
 public:
  const std::string& bytes() const { return b_; }

  void varint_field(int field, std::uint64_t v) {
    tag(field, 0);
    varint(v);
  }
  void int_field(int field, std::int64_t v) { varint_field(field, static_cast<std::uint64_t>(v)); }
  void float_field(int field, float v) {
    tag(field, 5);
    std::uint32_t u = 0;
    std::memcpy(&u, &v, sizeof u);
    for (int i = 0; i < 4; ++i) b_.push_back(static_cast<char>((u >> (8 * i)) & 0xffu));
  }
  void bytes_field(int field, const std::string& s) {
    tag(field, 2);
    varint(s.size());
    b_ += s;
  }
  void message_field(int field, const Message& m) { bytes_field(field, m.bytes()); }
  // Appends already-encoded fields (protobuf messages are concatenations of fields).
  void append(const Message& fields) { b_ += fields.bytes(); }

 private:
  void tag(int field, int wire_type) { varint(static_cast<std::uint64_t>(field) << 3 | static_cast<std::uint64_t>(wire_type)); }
  void varint(std::uint64_t v) {
    while (v >= 0x80) {
      b_.push_back(static_cast<char>((v & 0x7f) | 0x80));
      v >>= 7;
    }
    b_.push_back(static_cast<char>(v));
  }
  std::string b_;
};

// ONNX field numbers (onnx/onnx.proto).
namespace model_f { constexpr int ir_version = 1, producer_name = 2, producer_version = 3, doc_string = 6, graph = 7,
                    opset_import = 8, metadata_props = 14; }
namespace opset_f { constexpr int domain = 1, version = 2; }
namespace entry_f { constexpr int key = 1, value = 2; }
namespace graph_f { constexpr int node = 1, name = 2, initializer = 5, doc_string = 10, input = 11, output = 12; }
namespace node_f { constexpr int input = 1, output = 2, name = 3, op_type = 4, attribute = 5; }
namespace attr_f { constexpr int name = 1, f = 2, i = 3, ints = 8, type = 20; }
namespace attr_type { constexpr int kFloat = 1, kInt = 2, kInts = 7; }
namespace tensor_f { constexpr int dims = 1, data_type = 2, name = 8, raw_data = 9; }
namespace value_info_f { constexpr int name = 1, type = 2; }
namespace type_f { constexpr int tensor_type = 1; }
namespace tensor_type_f { constexpr int elem_type = 1, shape = 2; }
namespace shape_f { constexpr int dim = 1; }
namespace dim_f { constexpr int dim_value = 1, dim_param = 2; }
constexpr int kFloatType = 1;  // TensorProto.DataType.FLOAT
constexpr int kInt64Type = 7;  // TensorProto.DataType.INT64

struct Attribute {
  std::string name;
  bool is_float = true;
  float f = 0;
  std::int64_t i = 0;
  std::vector<std::int64_t> ints = {};  // non-empty: an INTS attribute (is_float, f and i unused)
};

struct Node {
  std::string op;
  std::vector<std::string> inputs;
  std::string output;
  std::vector<Attribute> attrs;
};

// The graph under construction: nodes (kept as values until finish, so that the last one's
// output can take the graph output's name), initializers, and fresh value names.
class GraphBuilder {
 public:
  // A float initializer named `name` with shape `dims` holding `n` floats.
  std::string initializer(const std::string& name, const std::vector<std::int64_t>& dims, const float* data, std::size_t n) {
    Message t;
    for (const std::int64_t d : dims) t.int_field(tensor_f::dims, d);
    t.int_field(tensor_f::data_type, kFloatType);
    t.bytes_field(tensor_f::name, name);
    std::string raw(n * sizeof(float), '\0');
    std::memcpy(raw.data(), data, raw.size());
    if constexpr (std::endian::native == std::endian::big) {
      // raw_data is little-endian by the ONNX spec.
      for (std::size_t k = 0; k < n; ++k)
        for (std::size_t a = 0, z = 3; a < z; ++a, --z) std::swap(raw[4 * k + a], raw[4 * k + z]);
    }
    t.bytes_field(tensor_f::raw_data, raw);
    initializers_.message_field(graph_f::initializer, t);
    return name;
  }
  // A 1-D int64 initializer (Slice's starts, ends and axes; Reshape's shape), or a scalar.
  std::string int64_initializer(const std::string& name, const std::vector<std::int64_t>& v, bool scalar = false) {
    Message t;
    if (!scalar) t.int_field(tensor_f::dims, static_cast<std::int64_t>(v.size()));
    t.int_field(tensor_f::data_type, kInt64Type);
    t.bytes_field(tensor_f::name, name);
    std::string raw;
    for (const std::int64_t x : v)
      for (int i = 0; i < 8; ++i) raw.push_back(static_cast<char>((static_cast<std::uint64_t>(x) >> (8 * i)) & 0xffu));
    t.bytes_field(tensor_f::raw_data, raw);
    initializers_.message_field(graph_f::initializer, t);
    return name;
  }
  std::string scalar_initializer(const std::string& name, float v) { return initializer(name, {}, &v, 1); }
  std::string vector_initializer(const std::string& name, const nn::Vector& v) {
    return initializer(name, {static_cast<std::int64_t>(v.size())}, v.data(), static_cast<std::size_t>(v.size()));
  }

  // Adds a node; returns its (single) output's name.
  std::string node(const std::string& op, const std::vector<std::string>& inputs, const std::vector<Attribute>& attrs = {}) {
    std::string out = op;
    out += '_';
    out += std::to_string(nodes_.size());
    nodes_.push_back({op, inputs, out, attrs});
    return out;
  }

  // The GraphProto's nodes and initializers; the value `result` becomes the output `name` (the
  // last node's output is renamed, or an Identity added if `result` is not the last node's).
  Message finish(const std::string& result, const std::string& name) {
    if (nodes_.empty() || nodes_.back().output != result) node("Identity", {result});
    nodes_.back().output = name;
    Message graph;
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
      const Node& nd = nodes_[k];
      Message n;
      for (const std::string& in : nd.inputs) n.bytes_field(node_f::input, in);
      n.bytes_field(node_f::output, nd.output);
      std::string node_name = nd.op;
      node_name += '_';
      node_name += std::to_string(k);
      n.bytes_field(node_f::name, node_name);
      n.bytes_field(node_f::op_type, nd.op);
      for (const Attribute& a : nd.attrs) {
        Message am;
        am.bytes_field(attr_f::name, a.name);
        if (!a.ints.empty()) {
          for (const std::int64_t v : a.ints) am.int_field(attr_f::ints, v);
          am.int_field(attr_f::type, attr_type::kInts);
        } else if (a.is_float) {
          am.float_field(attr_f::f, a.f);
          am.int_field(attr_f::type, attr_type::kFloat);
        } else {
          am.int_field(attr_f::i, a.i);
          am.int_field(attr_f::type, attr_type::kInt);
        }
        n.message_field(node_f::attribute, am);
      }
      graph.message_field(graph_f::node, n);
    }
    graph.append(initializers_);
    return graph;
  }

 private:
  std::vector<Node> nodes_;
  Message initializers_;  // the initializer fields, already encoded
};

Message float_rows_value_info(const std::string& name, std::int64_t features) {
  Message dim_n, dim_f;
  dim_n.bytes_field(dim_f::dim_param, "N");
  dim_f.int_field(dim_f::dim_value, features);
  Message shape;
  shape.message_field(shape_f::dim, dim_n);
  shape.message_field(shape_f::dim, dim_f);
  Message tensor_type;
  tensor_type.int_field(tensor_type_f::elem_type, kFloatType);
  tensor_type.message_field(tensor_type_f::shape, shape);
  Message type;
  type.message_field(type_f::tensor_type, tensor_type);
  Message vi;
  vi.bytes_field(value_info_f::name, name);
  vi.message_field(value_info_f::type, type);
  return vi;
}

std::string activation(GraphBuilder& g, const nn::ActivationSpec& act, const std::string& x) {
  switch (act.kind) {
    case nn::ActivationKind::identity:
      return x;
    case nn::ActivationKind::relu:
      return g.node("Relu", {x});
    case nn::ActivationKind::leaky_relu:
      return g.node("LeakyRelu", {x}, {{"alpha", true, act.alpha, 0}});
    case nn::ActivationKind::elu:
      return g.node("Elu", {x}, {{"alpha", true, act.alpha, 0}});
  }
  return x;
}

std::string dense(GraphBuilder& g, const nn::Dense& d, const float* params, const std::string& prefix, const std::string& x) {
  // W (outputs x inputs, column-major) is the row-major [inputs, outputs] B of Y = X B + b.
  const std::string w = g.initializer(prefix + "_W", {d.inputs, d.outputs}, params + d.weight_offset,
                                      static_cast<std::size_t>(d.inputs * d.outputs));
  const std::string b = g.initializer(prefix + "_b", {d.outputs}, params + d.bias_offset, static_cast<std::size_t>(d.outputs));
  const std::string y = g.node("Gemm", {x, w, b}, {{"transB", false, 0, 0}});
  return activation(g, d.act, y);
}

// A temporal conv on [N, in_channels, steps]: Conv with left padding (kernel - 1) * dilation
// (causal), nn/layers.h TemporalConv's tap order, then the activation.
std::string conv_node(GraphBuilder& g, const nn::TemporalConv& c, const float* params, const std::string& prefix,
                          const std::string& x) {
  // W_onnx[o][ch][i] = W(o, i * in + ch), W column-major out x (kernel * in).
  const nn::ConstMatMap w(params + c.dense.weight_offset, c.out_channels, c.kernel * c.in_channels);
  std::vector<float> k(static_cast<std::size_t>(c.out_channels * c.in_channels * c.kernel));
  for (nn::Index o = 0; o < c.out_channels; ++o)
    for (nn::Index ch = 0; ch < c.in_channels; ++ch)
      for (nn::Index i = 0; i < c.kernel; ++i)
        k[static_cast<std::size_t>((o * c.in_channels + ch) * c.kernel + i)] = w(o, i * c.in_channels + ch);
  const std::string wi = g.initializer(prefix + "_W", {c.out_channels, c.in_channels, c.kernel}, k.data(), k.size());
  const std::string b = g.initializer(prefix + "_b", {c.out_channels}, params + c.dense.bias_offset,
                                      static_cast<std::size_t>(c.out_channels));
  const std::string y = g.node("Conv", {x, wi, b},
                               {{"kernel_shape", false, 0, 0, {c.kernel}},
                                {"dilations", false, 0, 0, {c.dilation}},
                                {"pads", false, 0, 0, {(c.kernel - 1) * c.dilation, 0}}});
  return activation(g, c.dense.act, y);
}

// [N, steps * channels] (the window's blocks, oldest first) -> [N, channels, steps].
std::string to_temporal(GraphBuilder& g, const std::string& x, nn::Index steps, nn::Index channels, const std::string& prefix) {
  const std::string shape = g.int64_initializer(prefix + "_shape", {0, steps, channels});
  return g.node("Transpose", {g.node("Reshape", {x, shape})}, {{"perm", false, 0, 0, {0, 2, 1}}});
}

// Columns [first, first + count) of a [N, C] value.
std::string slice_columns(GraphBuilder& g, const std::string& x, std::int64_t first, std::int64_t count, const std::string& name) {
  const std::string starts = g.int64_initializer(name + "_starts", {first});
  const std::string ends = g.int64_initializer(name + "_ends", {first + count});
  const std::string axes = g.int64_initializer(name + "_axes", {1});
  return g.node("Slice", {x, starts, ends, axes});
}

// The head's following (nn/residual_head.h follow, Formulation::follow_parent) as a fixed number
// of passes: move = own + hidden_share * (move P), P the 112 x 112 0/1 matrix that takes each
// feature's followed feature (one 1 per followed column, so the product is exact). After as
// many passes as the deepest chain of followers, every entry is the native head's sequential
// sum: the same operations in the same order (to the rounding of a contracted multiply-add).
std::string follow_parents(GraphBuilder& g, const std::string& own, const std::string& hidden_share) {
  const std::vector<nn::Index> follow = parent_position_features();
  std::vector<float> pick(static_cast<std::size_t>(kFeatureCount * kFeatureCount), 0.0f);  // row-major [112, 112]
  std::vector<int> depth(follow.size(), 0);
  int passes = 0;
  for (std::size_t f = 0; f < follow.size(); ++f) {
    if (follow[f] < 0) continue;
    const auto p = static_cast<std::size_t>(follow[f]);
    pick[p * static_cast<std::size_t>(kFeatureCount) + f] = 1.0f;
    depth[f] = depth[p] + 1;
    passes = std::max(passes, depth[f]);
  }
  const std::string m = g.initializer("head_follow", {kFeatureCount, kFeatureCount}, pick.data(), pick.size());
  std::string move = own;
  for (int i = 0; i < passes; ++i)
    move = g.node("Add", {own, g.node("Mul", {hidden_share, g.node("MatMul", {move, m})})});
  return move;
}

// The residual head (nn/residual_head.h) on the chain's raw output [N, 224], with x and the
// visibility from the current frame's block of the input row, as Denoiser::run_features takes
// them (head_inputs_of_row): x = the block's 112 features; a joint is tracked where its flag is
// >= 0.5; a feature is observed (1) unless an occluded joint hides it (observed_features: its
// position and rotation, and its parent's rotation), i.e. observed = Relu(1 - occ M) for the
// 16 x 112 matrix M of what each occluded joint hides (occ M counts the hiding joints).
std::string residual_head(GraphBuilder& g, const Formulation& f, const std::string& input, const std::string& raw) {
  const std::int64_t block = static_cast<std::int64_t>(f.current_block()) * f.frame_inputs();
  const std::string x = slice_columns(g, input, block, kFeatureCount, "head_x");
  const std::string flags = slice_columns(g, input, block + kFeatureCount, kFeatureJointCount, "head_flags");
  const std::string half = g.scalar_initializer("head_half", 0.5f), one = g.scalar_initializer("head_one", 1.0f);
  const std::string tracked = g.node("Cast", {g.node("GreaterOrEqual", {flags, half})}, {{"to", false, 0, kFloatType}});
  std::vector<float> hides(static_cast<std::size_t>(kFeatureJointCount * kFeatureCount));  // row-major [16, 112]
  for (int j = 0; j < kFeatureJointCount; ++j) {
    observed_features(static_cast<std::uint16_t>(1u << j), hides.data() + static_cast<std::size_t>(j) * kFeatureCount);
    for (int k = 0; k < kFeatureCount; ++k) hides[static_cast<std::size_t>(j * kFeatureCount + k)] = 1.0f - hides[static_cast<std::size_t>(j * kFeatureCount + k)];
  }
  const std::string m = g.initializer("head_hides", {kFeatureJointCount, kFeatureCount}, hides.data(), hides.size());
  const std::string hidden = g.node("MatMul", {g.node("Sub", {one, tracked}), m});
  const std::string observed = g.node("Relu", {g.node("Sub", {one, hidden})});
  // bound * tanh(value / bound) for each half of raw.
  auto bounded = [&](std::int64_t first, double bound, const std::string& name) {
    const std::string b = g.scalar_initializer(name, static_cast<float>(bound));
    return g.node("Mul", {g.node("Tanh", {g.node("Div", {slice_columns(g, raw, first, kFeatureCount, name + "_raw"), b})}), b});
  };
  const std::string offset = bounded(0, f.occluded_bound, "head_occluded_bound");
  const std::string correction = bounded(kFeatureCount, f.bound, "head_bound");
  const std::string hidden_share = g.node("Sub", {one, observed});
  const std::string own = g.node("Add", {g.node("Mul", {observed, correction}), g.node("Mul", {hidden_share, offset})});
  std::string move = own;
  if (f.follow_parent) move = follow_parents(g, own, hidden_share);
  return g.node("Add", {x, move});
}

std::string json_text(const nlohmann::json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

}  // namespace

std::string onnx_model_bytes(const ModelFile& mf) {
  // Any formulation: the input is the network's row (the window's frame blocks), the output the
  // estimate (a residual model's head is in the graph).
  const Formulation& formulation = mf.formulation;
  const nn::Model& model = mf.model;
  const float* params = model.params.data();
  if (model.layers.empty()) throw std::invalid_argument("ONNX export: the model has no layers");
  for (std::size_t i = 0; i + 1 < model.layers.size(); ++i)
    if (nn::output_size(model.layers[i]) != nn::input_size(model.layers[i + 1]))
      throw std::invalid_argument("ONNX export: layer " + std::to_string(i) + " output does not fit layer " + std::to_string(i + 1));

  GraphBuilder g;
  std::string x = "features";
  bool temporal = false;  // x is [N, channels, steps] (between a temporal layer and its TakeStep)
  for (std::size_t i = 0; i < model.layers.size(); ++i) {
    const std::string prefix = "layer" + std::to_string(i);
    const nn::Layer& layer = model.layers[i];
    const bool takes_temporal = std::holds_alternative<nn::TemporalConv>(layer) || std::holds_alternative<nn::TemporalBlock>(layer) ||
                                std::holds_alternative<nn::TakeStep>(layer);
    if (temporal && !takes_temporal)
      throw std::invalid_argument("ONNX export: layer " + std::to_string(i) + " follows a temporal layer without a TakeStep");
    if (const auto* c = std::get_if<nn::TemporalConv>(&layer)) {
      if (!temporal) x = to_temporal(g, x, c->steps, c->in_channels, prefix);
      temporal = true;
      x = conv_node(g, *c, params, prefix, x);
    } else if (const auto* tb = std::get_if<nn::TemporalBlock>(&layer)) {
      if (!temporal) x = to_temporal(g, x, tb->steps, tb->channels, prefix);
      temporal = true;
      std::string h = x;
      for (std::size_t k = 0; k < tb->conv.size(); ++k) h = conv_node(g, tb->conv[k], params, prefix + "_" + std::to_string(k), h);
      x = g.node("Add", {x, h});
    } else if (const auto* ts = std::get_if<nn::TakeStep>(&layer)) {
      if (!temporal) x = to_temporal(g, x, ts->steps, ts->channels, prefix);
      temporal = false;
      x = g.node("Gather", {x, g.int64_initializer(prefix + "_step", {ts->step}, true)}, {{"axis", false, 0, 2}});
    } else if (const auto* z = std::get_if<nn::ZScore>(&layer)) {
      const std::string mean = g.vector_initializer(prefix + "_mean", z->mean);
      const std::string sd = g.vector_initializer(prefix + "_std", z->std);
      if (z->direction == nn::ZScoreDirection::normalise) {
        x = g.node("Div", {g.node("Sub", {x, mean}), sd});
      } else {
        x = g.node("Add", {g.node("Mul", {x, sd}), mean});
      }
    } else if (const auto* d = std::get_if<nn::Dense>(&layer)) {
      x = dense(g, *d, params, prefix, x);
    } else if (const auto* a = std::get_if<nn::Activation>(&layer)) {
      x = activation(g, a->act, x);
    } else if (const auto* r = std::get_if<nn::ResidualBlock>(&layer)) {
      std::string h = x;
      for (std::size_t k = 0; k < r->dense.size(); ++k) h = dense(g, r->dense[k], params, prefix + "_" + std::to_string(k), h);
      x = g.node("Add", {x, h});
    }
  }
  if (formulation.residual()) x = residual_head(g, formulation, "features", x);
  Message graph = g.finish(x, "denoised");
  graph.bytes_field(graph_f::name, "posemend_denoiser");
  graph.bytes_field(graph_f::doc_string,
                    formulation.is_paper()
                        ? "posemend denoiser: raw feature rows [N, 112] in (feature layout of posemend's mocap/kinect17.h), raw "
                          "denoised feature rows out; z-scoring is inside the graph"
                        : "posemend denoiser (" + formulation.describe() + "): network input rows [N, " +
                              std::to_string(formulation.inputs()) + "] in (window frame blocks, oldest first: 112 features" +
                              (formulation.residual() ? ", occluded ones held, then 16 visibility flags" : "") +
                              "; metadata 'formulation'), the estimated features [N, 112] of the current frame out" +
                              (formulation.residual() ? " (the residual head is inside the graph)" : ""));
  graph.message_field(graph_f::input, float_rows_value_info("features", nn::input_size(model.layers.front())));
  graph.message_field(graph_f::output, float_rows_value_info("denoised", kFeatureCount));

  Message m;
  m.int_field(model_f::ir_version, kOnnxIrVersion);
  Message opset;
  opset.bytes_field(opset_f::domain, "");
  opset.int_field(opset_f::version, kOnnxOpsetVersion);
  m.message_field(model_f::opset_import, opset);
  m.bytes_field(model_f::producer_name, "posemend");
  m.bytes_field(model_f::producer_version, "0.1.0");
  m.bytes_field(model_f::doc_string, "posemend skeleton denoiser (input 'features', output 'denoised')");
  m.message_field(model_f::graph, graph);

  // Metadata: what a runtime needs to build the input rows and read the output ones.
  // The pipeline through its one reader and writer, spelled as pipeline.js reads it. The layout
  // keys always (the build's when the model states none); the settings when the model states
  // them (absent, a runtime's defaults are the model's too).
  const nlohmann::json p = model_pipeline_to_json(read_model_pipeline(mf.pipeline, "model (pipeline)"));
  std::vector<std::pair<std::string, std::string>> props;
  for (const std::string key : {"feature_layout_version", "joint_order", "skeleton", "fps", "alignment", "scale"})
    if (key == "feature_layout_version" || key == "joint_order" || key == "skeleton" || mf.pipeline.contains(key))
      props.emplace_back(key, json_text(p.at(key)));
  props.emplace_back("architecture", model_spec_to_json(mf.spec).dump());
  // What builds the input rows (infer/formulation.h): kind, window, lookahead, bounds.
  props.emplace_back("formulation", formulation_to_json(formulation).dump());
  for (const auto& [k, v] : props) {
    Message e;
    e.bytes_field(entry_f::key, k);
    e.bytes_field(entry_f::value, v);
    m.message_field(model_f::metadata_props, e);
  }
  return m.bytes();
}

void write_onnx(const ModelFile& model, const std::string& path) {
  write_file_atomically(path, onnx_model_bytes(model));
}

void export_onnx(const std::string& model_path, const std::string& onnx_path) {
  if (!std::filesystem::exists(model_path)) throw InputError({model_path, 0, 0}, "model file not found");
  write_onnx(load_model(model_path), onnx_path);
}

}  // namespace posemend
