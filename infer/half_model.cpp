#include "infer/half_model.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <variant>

#include "nn/kernels.h"

namespace posemend {

namespace {

constexpr nn::Index kPad = 32;  // halves per 64-byte line

nn::Index round_up(nn::Index n) { return (n + kPad - 1) / kPad * kPad; }
constexpr nn::Index kPadW8a8 = 64;  // int8 per vpdpbusd step
nn::Index round_up_w8a8(nn::Index n) { return (n + kPadW8a8 - 1) / kPadW8a8 * kPadW8a8; }

// w8a8: x[0, n) quantised to u = q + 128 (the header's rule, with the division done as one
// multiplication by 127 / max |x| and the rounding to nearest even by the 1.5 * 2^23 trick, so
// that the loops vectorise on the baseline instruction set), u[n, stride) = 128 (q = 0; those
// weights are 0). Returns sx = max |x| / 127, or NaN when x holds a non-finite value.
float quantise_activations(const float* x, nn::Index n, nn::Index stride, std::uint8_t* u) {
  float m[8] = {};
  nn::Index i = 0;
  for (; i + 8 <= n; i += 8)
    for (int l = 0; l < 8; ++l) {
      const float a = std::abs(x[i + l]);
      m[l] = m[l] > a ? m[l] : a;
    }
  float amax = 0.0f;
  for (; i < n; ++i) amax = std::max(amax, std::abs(x[i]));
  for (const float v : m) amax = std::max(amax, v);
  for (nn::Index k = 0; k < n; ++k)
    if (!std::isfinite(x[k])) return std::numeric_limits<float>::quiet_NaN();
  const float sx = amax / 127.0f;
  const float inv = amax > 0.0f ? 127.0f / amax : 0.0f;
  constexpr float kRound = 12582912.0f;  // 1.5 * 2^23: (v + kRound) - kRound is v rounded to nearest even, |v| <= 2^22
  for (nn::Index k = 0; k < n; ++k) {
    const float q = std::clamp((x[k] * inv + kRound) - kRound, -127.0f, 127.0f);
    u[k] = static_cast<std::uint8_t>(static_cast<std::int32_t>(q) + 128);
  }
  std::fill(u + n, u + stride, std::uint8_t{128});
  return sx;
}

// The portable w8a8 product: the same integer sums as nn/kernels.h w8a8_gemv.
void w8a8_rows_portable(const std::int8_t* w, const std::int32_t* row_sum, nn::Index rows, nn::Index stride, const std::uint8_t* u,
                        float sx, float* y) {
  for (nn::Index o = 0; o < rows; ++o) {
    const std::int8_t* row = w + o * stride;
    std::int32_t acc = 0;
    for (nn::Index i = 0; i < stride; ++i) acc += static_cast<std::int32_t>(row[i]) * static_cast<std::int32_t>(u[i]);
    y[o] = static_cast<float>(acc - 128 * row_sum[o]) * sx;
  }
}

// The activations of nn/layers.cpp, elementwise in fp32 (same formulas, so identity/relu/leaky
// give the same bits for the same pre-activation; elu uses std::expm1 like Eigen's expm1 up to
// its last-bit accuracy).
void activate(const nn::ActivationSpec& act, float* y, nn::Index n) {
  const float alpha = act.alpha;
  switch (act.kind) {
    case nn::ActivationKind::identity:
      return;
    case nn::ActivationKind::relu:
      for (nn::Index i = 0; i < n; ++i) y[i] = std::max(y[i], 0.0f);
      return;
    case nn::ActivationKind::leaky_relu:
      for (nn::Index i = 0; i < n; ++i) y[i] = y[i] > 0.0f ? y[i] : alpha * y[i];
      return;
    case nn::ActivationKind::elu:
      for (nn::Index i = 0; i < n; ++i) y[i] = y[i] > 0.0f ? y[i] : alpha * std::expm1(y[i]);
      return;
  }
}


// The portable product: y[o] = sum_i widen(w[o][i]) x[i], in input order.
template <class T, class Widen>
void scalar_rows_impl(const T* w, nn::Index rows, nn::Index inputs, nn::Index stride, const float* x, float* y, Widen widen) {
  for (nn::Index o = 0; o < rows; ++o) {
    const T* row = w + o * stride;
    float acc = 0.0f;
    for (nn::Index i = 0; i < inputs; ++i) acc += widen(row[i]) * x[i];
    y[o] = acc;
  }
}

}  // namespace

const char* to_string(WeightFormat format) {
  switch (format) {
    case WeightFormat::fp16:
      return "fp16";
    case WeightFormat::bf16:
      return "bf16";
    case WeightFormat::int8:
      return "int8";
    case WeightFormat::w8a8:
      return "w8a8";
  }
  return "?";
}

float quantise_int8_row(std::span<const float> row, std::span<std::int8_t> q) {
  POSEMEND_CHECK(q.size() == row.size(), "quantise_int8_row: " + std::to_string(row.size()) + " weights, " +
                                                std::to_string(q.size()) + " int8 slots");
  float amax = 0.0f;
  for (std::size_t i = 0; i < row.size(); ++i) {
    POSEMEND_CHECK(std::isfinite(row[i]), "HalfModel: weight " + std::to_string(row[i]) + " (input " + std::to_string(i) +
                                                 ") is not finite: int8 needs finite weights");
    amax = std::max(amax, std::abs(row[i]));
  }
  const float scale = amax / 127.0f;
  for (std::size_t i = 0; i < row.size(); ++i) {
    // nearbyint rounds to nearest even in the default rounding mode; the clamp only matters when
    // amax / 127 rounded down so that amax / scale lands a hair above 127.
    const float v = scale > 0.0f ? std::nearbyint(row[i] / scale) : 0.0f;
    q[i] = static_cast<std::int8_t>(std::clamp(v, -127.0f, 127.0f));
  }
  return scale;
}

// Round to nearest even with integer arithmetic (F. Giesen's float_to_half_fast3_rtne), so the
// stored weights are the same bits with or without F16C.
std::uint16_t float_to_fp16(float f) {
  const std::uint32_t x = std::bit_cast<std::uint32_t>(f);
  const auto sign = static_cast<std::uint16_t>((x >> 16) & 0x8000u);
  std::uint32_t a = x & 0x7fffffffu;
  if (a >= 0x7f800000u)  // inf or NaN (NaN keeps a quiet payload bit)
    return static_cast<std::uint16_t>(sign | 0x7c00u | (a > 0x7f800000u ? 0x200u | ((a >> 13) & 0x3ffu) : 0u));
  if (a >= 0x477ff000u) return static_cast<std::uint16_t>(sign | 0x7c00u);  // rounds to >= 65520: infinity
  if (a < 0x38800000u) {
    // Below 2^-14: an fp16 subnormal. Adding 0.5f aligns the bits so that the FPU's own
    // round-to-nearest-even does the rounding.
    const float v = std::bit_cast<float>(a) + 0.5f;
    return static_cast<std::uint16_t>(sign | (std::bit_cast<std::uint32_t>(v) - 0x3f000000u));
  }
  const std::uint32_t odd = (a >> 13) & 1u;
  a += 0xc8000fffu;  // rebias the exponent (15 - 127) << 23, plus the rounding bias 0xfff
  a += odd;
  return static_cast<std::uint16_t>(sign | (a >> 13));
}

float fp16_to_float(std::uint16_t h) {
  const std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16;
  const std::uint32_t em = h & 0x7fffu;
  if (em >= 0x7c00u) return std::bit_cast<float>(sign | 0x7f800000u | ((em & 0x3ffu) << 13));
  if (em < 0x400u) {
    const float v = static_cast<float>(em) * 0x1p-24f;  // exact
    return sign != 0 ? -v : v;
  }
  return std::bit_cast<float>(sign | ((em << 13) + 0x38000000u));
}

std::uint16_t float_to_bf16(float f) {
  const std::uint32_t x = std::bit_cast<std::uint32_t>(f);
  if ((x & 0x7fffffffu) > 0x7f800000u) return static_cast<std::uint16_t>((x >> 16) | 0x40u);  // quiet NaN
  const std::uint32_t rounded = x + 0x7fffu + ((x >> 16) & 1u);
  return static_cast<std::uint16_t>(rounded >> 16);
}

float bf16_to_float(std::uint16_t h) { return std::bit_cast<float>(static_cast<std::uint32_t>(h) << 16); }

bool HalfModel::simd() {
  const nn::detail::Kernels& k = nn::detail::kernels();
  return k.half_gemv != nullptr && k.int8_gemv != nullptr;
}

void HalfModel::store_half_rows(const nn::ConstMatMap& w, const HDense& h) {
  weights_.resize(h.offset + static_cast<std::size_t>(h.outputs * h.stride), 0);
  const bool fp16 = format_ == WeightFormat::fp16;
  for (nn::Index o = 0; o < h.outputs; ++o) {
    std::uint16_t* row = weights_.data() + h.offset + static_cast<std::size_t>(o * h.stride);
    for (nn::Index i = 0; i < h.inputs; ++i) {
      const float v = w(o, i);
      const std::uint16_t q = fp16 ? float_to_fp16(v) : float_to_bf16(v);
      const float back = fp16 ? fp16_to_float(q) : bf16_to_float(q);
      POSEMEND_CHECK(!std::isfinite(v) || std::isfinite(back),
                     std::string("HalfModel: weight ") + std::to_string(v) + " (output " + std::to_string(o) +
                            ", input " + std::to_string(i) + ") is out of " + to_string(format_) + " range");
      row[i] = q;
    }
  }
}

void HalfModel::store_int8_rows(const nn::ConstMatMap& w, HDense& h) {
  weights8_.resize(h.offset + static_cast<std::size_t>(h.outputs * h.stride), 0);
  h.scale.resize(static_cast<std::size_t>(h.outputs));
  std::vector<float> row(static_cast<std::size_t>(h.inputs));
  for (nn::Index o = 0; o < h.outputs; ++o) {
    for (nn::Index i = 0; i < h.inputs; ++i) row[static_cast<std::size_t>(i)] = w(o, i);
    std::int8_t* q = weights8_.data() + h.offset + static_cast<std::size_t>(o * h.stride);
    try {
      h.scale[static_cast<std::size_t>(o)] = quantise_int8_row(row, std::span<std::int8_t>(q, row.size()));
    } catch (const CheckError& e) {
      throw CheckError(std::string(e.what()) + " (output " + std::to_string(o) + ")");
    }
  }
  if (format_ != WeightFormat::w8a8) return;
  h.row_sum.assign(static_cast<std::size_t>(h.outputs), 0);
  for (nn::Index o = 0; o < h.outputs; ++o) {
    const std::int8_t* q = weights8_.data() + h.offset + static_cast<std::size_t>(o * h.stride);
    for (nn::Index i = 0; i < h.inputs; ++i) h.row_sum[static_cast<std::size_t>(o)] += q[i];
  }
}

void HalfModel::add_dense(const nn::Dense& d, const float* params, std::vector<HDense>& into) {
  POSEMEND_CHECK(d.inputs > 0 && d.outputs > 0, "HalfModel: Dense of " + nn::shape_str(d.outputs, d.inputs));
  HDense h;
  h.inputs = d.inputs;
  h.outputs = d.outputs;
  const bool int8 = format_ == WeightFormat::int8 || format_ == WeightFormat::w8a8;
  h.stride = format_ == WeightFormat::w8a8 ? round_up_w8a8(d.inputs) : round_up(d.inputs);
  h.offset = int8 ? weights8_.size() : weights_.size();
  h.act = d.act;
  const nn::ConstMatMap w = nn::weight_map(d, params);  // outputs x inputs, column-major
  const nn::ConstVecMap b = nn::bias_map(d, params);
  h.bias.assign(b.data(), b.data() + b.size());
  if (int8) {
    store_int8_rows(w, h);
  } else {
    store_half_rows(w, h);
  }
  max_width_ = std::max({max_width_, h.stride, round_up(h.outputs)});
  into.push_back(std::move(h));
}

std::size_t HalfModel::weight_bytes() const {
  std::size_t scales = 0;
  for (const Step& s : steps_)
    for (const HDense& d : s.dense) scales += d.scale.size() * sizeof(float) + d.row_sum.size() * sizeof(std::int32_t);
  return weights_.size() * sizeof(std::uint16_t) + weights8_.size() * sizeof(std::int8_t) + scales;
}

// One layer of the chain into its step: layer kinds HalfModel does not run (any other member of
// nn::Layer) are refused at run time with a CheckError naming the layer's index.
void HalfModel::add_layer(const nn::Layer& layer, std::size_t index, const float* params, Step& s) {
  std::visit(
      [&](const auto& l) {
        using L = std::decay_t<decltype(l)>;
        if constexpr (std::is_same_v<L, nn::ZScore>) {
          POSEMEND_CHECK(l.std.size() == l.mean.size(), "HalfModel: ZScore mean and std sizes differ");
          s.kind = l.direction == nn::ZScoreDirection::normalise ? Step::Kind::zscore_normalise
                                                                 : Step::Kind::zscore_denormalise;
          s.mean.assign(l.mean.data(), l.mean.data() + l.mean.size());
          s.std.assign(l.std.data(), l.std.data() + l.std.size());
        } else if constexpr (std::is_same_v<L, nn::Dense>) {
          s.kind = Step::Kind::dense;
          add_dense(l, params, s.dense);
        } else if constexpr (std::is_same_v<L, nn::Activation>) {
          s.kind = Step::Kind::activation;
          s.act = l.act;
        } else if constexpr (std::is_same_v<L, nn::ResidualBlock>) {
          POSEMEND_CHECK(!l.dense.empty(), "HalfModel: ResidualBlock has no dense layers");
          s.kind = Step::Kind::residual;
          for (const nn::Dense& d : l.dense) {
            POSEMEND_CHECK(d.inputs == l.width && d.outputs == l.width,
                           "HalfModel: ResidualBlock of width " + std::to_string(l.width) + " holds a Dense of " +
                                  nn::shape_str(d.outputs, d.inputs));
            add_dense(d, params, s.dense);
          }
        } else {
          constexpr bool temporal =
              std::is_same_v<L, nn::TemporalConv> || std::is_same_v<L, nn::TemporalBlock> || std::is_same_v<L, nn::TakeStep>;
          throw CheckError("HalfModel: layer " + std::to_string(index) +
                               (temporal ? std::string(" is a temporal layer (model kind tcn)")
                                         : " is of a kind (nn::Layer alternative " + std::to_string(layer.index()) + ")") +
                               " that reduced-precision weights (fp16, bf16, int8, w8a8) do not run; use fp32");
        }
      },
      layer);
}

HalfModel::HalfModel(const nn::Model& model, HalfFormat format) : format_(format) {
  POSEMEND_CHECK(!model.layers.empty(), "HalfModel: the model has no layers");
  const float* params = model.params.data();
  nn::Index size = nn::input_size(model.layers.front());
  inputs_ = size;
  max_width_ = round_up(size);
  for (std::size_t li = 0; li < model.layers.size(); ++li) {
    const nn::Layer& layer = model.layers[li];
    POSEMEND_CHECK(nn::input_size(layer) == size, "HalfModel: layer " + std::to_string(li) + " takes " +
                                                         std::to_string(nn::input_size(layer)) + " features, the previous gives " +
                                                         std::to_string(size));
    Step s;
    s.size = size;
    add_layer(layer, li, params, s);
    size = nn::output_size(layer);
    max_width_ = std::max(max_width_, round_up(size));
    steps_.push_back(std::move(s));
  }
  outputs_ = size;
}

void HalfModel::prepare(Scratch& scratch) const {
  const auto stride = static_cast<std::size_t>(max_width_);
  if (scratch.stride_ < stride) {
    scratch.data_.assign(3 * stride, 0.0f);
    scratch.quantised_.assign(static_cast<std::size_t>(round_up_w8a8(max_width_)), 0);
    scratch.stride_ = stride;
  }
}

template <bool kSimd>
void HalfModel::dense_forward(const HDense& d, const float* x, float* y, bool reverse, std::uint8_t* quantised) const {
  if (format_ == WeightFormat::w8a8) {
    const std::int8_t* w = weights8_.data() + d.offset;
    const float sx = quantise_activations(x, d.inputs, d.stride, quantised);
    const auto kernel = kSimd ? nn::detail::kernels().w8a8_gemv : nullptr;
    if (!std::isfinite(sx)) {
      std::fill(y, y + d.outputs, std::numeric_limits<float>::quiet_NaN());  // as an fp32 product would give
    } else if (kernel != nullptr) {
      kernel(w, d.row_sum.data(), d.outputs, d.stride, reverse, quantised, sx, y);
    } else {
      w8a8_rows_portable(w, d.row_sum.data(), d.outputs, d.stride, quantised, sx, y);
    }
    for (nn::Index o = 0; o < d.outputs; ++o) y[o] *= d.scale[static_cast<std::size_t>(o)];
  } else if (format_ == WeightFormat::int8) {
    const std::int8_t* w = weights8_.data() + d.offset;
    if constexpr (kSimd) {
      nn::detail::kernels().int8_gemv(w, d.outputs, d.stride, reverse, x, y);
    } else {
      scalar_rows_impl(w, d.outputs, d.inputs, d.stride, x, y, [](std::int8_t q) { return static_cast<float>(q); });
    }
    for (nn::Index o = 0; o < d.outputs; ++o) y[o] *= d.scale[static_cast<std::size_t>(o)];
  } else {
    const std::uint16_t* w = weights_.data() + d.offset;
    if constexpr (kSimd) {
      // The path's kernel (nn/kernels.h: AVX2 or AVX-512, chosen at run time); run() only takes
      // this branch when there is one.
      nn::detail::kernels().half_gemv(format_ == WeightFormat::fp16, w, d.outputs, d.stride, reverse, x, y);
    } else if (format_ == WeightFormat::fp16) {
      scalar_rows_impl(w, d.outputs, d.inputs, d.stride, x, y, fp16_to_float);
    } else {
      scalar_rows_impl(w, d.outputs, d.inputs, d.stride, x, y, bf16_to_float);
    }
  }
  for (nn::Index o = 0; o < d.outputs; ++o) y[o] += d.bias[static_cast<std::size_t>(o)];
  activate(d.act, y, d.outputs);
  // The next product reads up to its padded stride: keep the padding zero (the buffer may hold
  // a wider layer's values from earlier).
  std::fill(y + d.outputs, y + round_up(d.outputs), 0.0f);
}

template <bool kSimd>
void HalfModel::run_impl(const float* in, float* out, Scratch& scratch) const {
  prepare(scratch);
  float* buf[3] = {scratch.data_.data(), scratch.data_.data() + scratch.stride_, scratch.data_.data() + 2 * scratch.stride_};
  // Alternate the direction in which the rows of each product are visited from one call to
  // the next: the rows read last by the previous call are read first, while they are still in
  // L2 (the weights are larger than L2, so a fixed order would find none of them there). The
  // rows are independent, so the results do not change (each row's sum is the same).
  const bool reverse = (scratch.calls_++ & 1u) != 0;
  float* cur = buf[0];
  std::copy(in, in + inputs_, cur);
  std::fill(cur + inputs_, cur + round_up(inputs_), 0.0f);
  int cur_i = 0;
  for (const Step& s : steps_) {
    switch (s.kind) {
      case Step::Kind::zscore_normalise:
        for (nn::Index i = 0; i < s.size; ++i) {
          const auto u = static_cast<std::size_t>(i);
          cur[i] = (cur[i] - s.mean[u]) / s.std[u];
        }
        break;
      case Step::Kind::zscore_denormalise:
        for (nn::Index i = 0; i < s.size; ++i) {
          const auto u = static_cast<std::size_t>(i);
          cur[i] = cur[i] * s.std[u] + s.mean[u];
        }
        break;
      case Step::Kind::activation:
        activate(s.act, cur, s.size);
        break;
      case Step::Kind::dense: {
        const int next = (cur_i + 1) % 3;
        dense_forward<kSimd>(s.dense.front(), cur, buf[next], reverse, scratch.quantised_.data());
        cur_i = next;
        cur = buf[next];
        break;
      }
      case Step::Kind::residual: {
        // h stays in cur; the chain ping-pongs between the two other buffers.
        const int a = (cur_i + 1) % 3, b = (cur_i + 2) % 3;
        const float* x = cur;
        int dst = a;
        for (const HDense& d : s.dense) {
          dense_forward<kSimd>(d, x, buf[dst], reverse, scratch.quantised_.data());
          x = buf[dst];
          dst = dst == a ? b : a;
        }
        for (nn::Index i = 0; i < s.size; ++i) cur[i] += x[i];
        break;
      }
    }
  }
  std::copy(cur, cur + outputs_, out);
}

void HalfModel::run(std::span<const float> in, std::span<float> out, Scratch& scratch) const {
  POSEMEND_CHECK(static_cast<nn::Index>(in.size()) == inputs_ && static_cast<nn::Index>(out.size()) == outputs_,
                 "HalfModel::run: in has " + std::to_string(in.size()) + " floats, out " + std::to_string(out.size()) +
                        "; the model maps " + std::to_string(inputs_) + " to " + std::to_string(outputs_));
  if (simd()) {
    run_impl<true>(in.data(), out.data(), scratch);
  } else {
    run_impl<false>(in.data(), out.data(), scratch);
  }
}

void HalfModel::run_scalar(std::span<const float> in, std::span<float> out, Scratch& scratch) const {
  POSEMEND_CHECK(static_cast<nn::Index>(in.size()) == inputs_ && static_cast<nn::Index>(out.size()) == outputs_,
                 "HalfModel::run_scalar: in has " + std::to_string(in.size()) + " floats, out " +
                        std::to_string(out.size()) + "; the model maps " + std::to_string(inputs_) + " to " +
                        std::to_string(outputs_));
  run_impl<false>(in.data(), out.data(), scratch);
}

void HalfModel::run_rows(std::span<const float> in, std::span<float> out, Scratch& scratch) const {
  const auto ni = static_cast<std::size_t>(inputs_), no = static_cast<std::size_t>(outputs_);
  POSEMEND_CHECK(in.size() % ni == 0 && out.size() % no == 0 && in.size() / ni == out.size() / no,
                 "HalfModel::run_rows: " + std::to_string(in.size()) + " input floats and " +
                        std::to_string(out.size()) + " output floats are not rows of " + std::to_string(inputs_) +
                        " and " + std::to_string(outputs_));
  const std::size_t rows = in.size() / ni;
  for (std::size_t r = 0; r < rows; ++r) run(in.subspan(r * ni, ni), out.subspan(r * no, no), scratch);
}

}  // namespace posemend
