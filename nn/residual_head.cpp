#include "nn/residual_head.h"

#include <cmath>

namespace posemend::nn {

void validate(const ResidualHead& head) {
  POSEMEND_CHECK(head.features >= 1, "ResidualHead.features: expected a positive size, got " + std::to_string(head.features));
  POSEMEND_CHECK(head.bound > 0.0f && std::isfinite(head.bound),
                 "ResidualHead.bound: expected a finite bound > 0, got " + std::to_string(head.bound));
  POSEMEND_CHECK(head.occluded_bound > 0.0f && std::isfinite(head.occluded_bound),
                 "ResidualHead.occluded_bound: expected a finite bound > 0, got " + std::to_string(head.occluded_bound));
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
  for (Index j = 0; j < x.cols(); ++j) {
    const auto v = raw.col(j).head(f).array();
    const auto c = raw.col(j).tail(f).array();
    const auto m = observed.col(j).array();
    y.col(j).array() = x.col(j).array() + m * (b * (c / b).tanh()) + (1.0f - m) * (big * (v / big).tanh());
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
  for (Index j = 0; j < dy.cols(); ++j) {
    const auto m = observed.col(j).array();
    const auto g = dy.col(j).array();
    const auto t = (raw.col(j).tail(f).array() / b).tanh();
    const auto u = (raw.col(j).head(f).array() / big).tanh();
    draw.col(j).head(f).array() = (1.0f - m) * (1.0f - u * u) * g;
    draw.col(j).tail(f).array() = m * (1.0f - t * t) * g;
    if (want_dx) dx.col(j) += dy.col(j);
  }
}

}  // namespace posemend::nn
