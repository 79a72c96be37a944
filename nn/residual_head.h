// The occlusion-aware residual output head (issue 12). Not a chain layer: besides the network's
// output it reads the network's input features and which of them the sensor observed, so the
// model chain (nn/model.h) ends before it and train_step_with_head (nn/train_step.h) and the
// denoiser (infer/denoiser.h) apply it after the chain.
//
// For F features and a batch of B samples:
//   raw       2F x B   the chain's output: rows [0, F) the value offset v, rows [F, 2F) the correction c
//   x         F x B    the input features (what the sensor gave; for occluded features, what the
//                      caller holds for them, e.g. their last observed value)
//   observed  F x B    1 where the input's value is the sensor's, 0 where it is occluded; values
//                      in between blend the two
//   y         F x B    y = x + observed * b * tanh(c / b) + (1 - observed) * B * tanh(v / B)
// So for observed features the network predicts a correction to the input, bounded by b in
// magnitude (about c itself while |c| << b), and for occluded features it predicts the value,
// as an offset from what x holds bounded by B (B >> b: a joint moves while it is hidden; bounded
// so that a pose unlike any in training cannot send a hidden joint arbitrarily far). A chain
// output of 0 returns x exactly.
//
// Following (optional, `follow`): a feature f with follow[f] = p >= 0 also takes the whole move
// of feature p wherever f is occluded. With d = y - x computed in feature order (p < f, so p's
// is final when f's is formed),
//   d[f] = observed * b * tanh(c / b) + (1 - observed) * (B * tanh(v / B) + d[p]),
// so a hidden wrist moves with its elbow's correction (which, hidden too, moves with its
// shoulder's): the held offset from the parent stays, and the parent's correction is not lost.
// Observed features (observed = 1) are unchanged by it.
#pragma once

#include "nn/tensor.h"

namespace posemend::nn {

struct ResidualHead {
  Index features = 0;  // F
  float bound = 0.2f;           // b > 0, in the features' units
  float occluded_bound = 1.0f;  // B > 0, in the features' units
  std::vector<Index> follow;    // empty (none), or F entries: -1 or the feature (< f) whose move f follows
};

// Throws CheckError unless features >= 1, both bounds are finite and > 0, and follow is empty or
// has F entries, each -1 or in [0, f).
void validate(const ResidualHead& head);

// requires raw: 2F x B, x and observed: F x B, y: F x B (not aliasing the others).
// ensures every entry of y is written.
void forward(const ResidualHead& head, const ConstMatRef& raw, const ConstMatRef& x, const ConstMatRef& observed, MatRef y);

// requires raw, observed as given to forward; dy: dL/dy, F x B.
// ensures draw (2F x B) is ASSIGNED dL/draw; dx, when it has F rows, is ACCUMULATED (+=) with
// dL/dx (pass an empty view to skip it). No gradient flows to `observed` (it is data).
void backward(const ResidualHead& head, const ConstMatRef& raw, const ConstMatRef& observed, const ConstMatRef& dy, MatRef draw,
              MatRef dx);

}  // namespace posemend::nn
