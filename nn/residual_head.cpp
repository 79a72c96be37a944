#include "nn/residual_head.h"

#include <cmath>

namespace posemend::nn {

void validate(const ResidualHead& head) {
  POSEMEND_CHECK(head.features >= 1, "ResidualHead.features: expected a positive size, got " + std::to_string(head.features));
  POSEMEND_CHECK(head.bound > 0.0f && std::isfinite(head.bound),
                 "ResidualHead.bound: expected a finite bound > 0, got " + std::to_string(head.bound));
  POSEMEND_CHECK(head.occluded_bound > 0.0f && std::isfinite(head.occluded_bound),
                 "ResidualHead.occluded_bound: expected a finite bound > 0, got " + std::to_string(head.occluded_bound));
  POSEMEND_CHECK(head.follow.empty() || static_cast<Index>(head.follow.size()) == head.features,
                 "ResidualHead.follow: expected 0 or " + std::to_string(head.features) + " entries, got " +
                     std::to_string(head.follow.size()));
  for (std::size_t f = 0; f < head.follow.size(); ++f) {
    const Index p = head.follow[f];
    POSEMEND_CHECK(p >= -1 && p < static_cast<Index>(f), "ResidualHead.follow[" + std::to_string(f) +
                                                             "]: expected -1 or an earlier feature, got " + std::to_string(p));
  }
}

namespace {

void check_shapes(const ResidualHead& h, const ConstMatRef& raw, const ConstMatRef& observed, const ConstMatRef& other,
                  const char* what) {
  validate(h);
  const Index f = h.features;
  POSEMEND_CHECK(raw.rows() == 2 * f && observed.rows() == f && other.rows() == f && raw.cols() == observed.cols() &&
                        raw.cols() == other.cols(),
                 std::string("ResidualHead ") + what + ": raw is " + shape_of(raw) + ", observed " + shape_of(observed) +
                        " and the third " + shape_of(other) + ", expected " + shape_str(2 * f, raw.cols()) + " and " +
                        shape_str(f, raw.cols()) + " twice");
}

}  // namespace

void forward(const ResidualHead& h, const ConstMatRef& raw, const ConstMatRef& x, const ConstMatRef& observed, MatRef y) {
  check_shapes(h, raw, observed, x, "forward");
  POSEMEND_CHECK(y.rows() == h.features && y.cols() == x.cols(), "ResidualHead forward: y is " + shape_of(y));
  const Index f = h.features;
  const float b = h.bound, big = h.occluded_bound;
  Vector move(h.follow.empty() ? 0 : f);
  for (Index j = 0; j < x.cols(); ++j) {
    const auto v = raw.col(j).head(f).array();
    const auto c = raw.col(j).tail(f).array();
    const auto m = observed.col(j).array();
    if (h.follow.empty()) {
      y.col(j).array() = x.col(j).array() + m * (b * (c / b).tanh()) + (1.0f - m) * (big * (v / big).tanh());
      continue;
    }
    // Following: the moves d first, in feature order (d[p] is final when d[f] takes it), then
    // y = x + d (the ONNX graph's order, infer/onnx_export.cpp follow_parents).
    move = m * (b * (c / b).tanh()) + (1.0f - m) * (big * (v / big).tanh());
    for (std::size_t k = 0; k < h.follow.size(); ++k) {
      const Index fi = static_cast<Index>(k), p = h.follow[k];
      if (p >= 0) move(fi) += (1.0f - observed(fi, j)) * move(p);
    }
    y.col(j) = x.col(j) + move;
  }
}

void backward(const ResidualHead& h, const ConstMatRef& raw, const ConstMatRef& observed, const ConstMatRef& dy, MatRef draw,
              MatRef dx) {
  check_shapes(h, raw, observed, dy, "backward");
  POSEMEND_CHECK(draw.rows() == 2 * h.features && draw.cols() == dy.cols(), "ResidualHead backward: draw is " + shape_of(draw));
  const bool want_dx = dx.rows() > 0;
  if (want_dx) POSEMEND_CHECK(dx.rows() == h.features && dx.cols() == dy.cols(), "ResidualHead backward: dx is " + shape_of(dx));
  const Index f = h.features;
  const float b = h.bound, big = h.occluded_bound;
  Vector carried(f);  // dL/dd: dy plus what the followers pass back
  for (Index j = 0; j < dy.cols(); ++j) {
    const auto m = observed.col(j).array();
    carried = dy.col(j);
    if (!h.follow.empty()) {
      // d[f] enters y[f] and, through (1 - m[f]), d[follow[f]]: back in reverse feature order.
      for (Index fi = f - 1; fi >= 0; --fi) {
        const Index p = h.follow[static_cast<std::size_t>(fi)];
        if (p >= 0) carried(p) += (1.0f - observed(fi, j)) * carried(fi);
      }
    }
    const auto g = carried.array();
    const auto t = (raw.col(j).tail(f).array() / b).tanh();
    const auto u = (raw.col(j).head(f).array() / big).tanh();
    draw.col(j).head(f).array() = (1.0f - m) * (1.0f - u * u) * g;
    draw.col(j).tail(f).array() = m * (1.0f - t * t) * g;
    if (want_dx) dx.col(j) += dy.col(j);
  }
}

}  // namespace posemend::nn
