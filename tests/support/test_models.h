// Small untrained models for the inference tests (denoise, the C library, the viewer): a
// one-block ResNet whose z-scores are fitted on the features of a sequence.
#pragma once

#include <string>

#include "infer/formulation.h"
#include "infer/model_file.h"
#include "mocap/kinect17.h"
#include "nn/model.h"

namespace posemend::test {

// A model file holding a one-block, one-layer ResNet of `width` (He-initialised from `seed`),
// its z-scores fitted on the features of `fit` plus N(0, 0.05) noise drawn from `noise_seed` (so
// that no feature is constant), pipeline settings kinect17 / full alignment / `scale` / 30 fps,
// and a training note saying it is not trained.
ModelFile fitted_resnet_file(const PoseSequence& fit, int width, unsigned seed, unsigned noise_seed,
                             const std::string& scale = "first-frame");

// The same for any formulation (infer/formulation.h; e.g. the live model's residual window): a
// one-block ResNet of `width` whose input z-scores are fitted on the network's input rows of
// `fit` (with noise; occlusions held and flagged as the formulation says) and whose output
// de-normalisation has standard deviation `output_std` (so that a residual head's tanh is not
// saturated by an untrained network), formulation f, pipeline as above.
// `kind` tcn makes a temporal convolution network (kernel 3, blocks 2) over the formulation's window.
ModelFile fitted_formulation_file(const PoseSequence& fit, const Formulation& f, int width, unsigned seed, unsigned noise_seed,
                                  float output_std = 0.05f, const std::string& scale = "first-frame",
                                  nn::ModelKind kind = nn::ModelKind::resnet);

// Makes a model of width 2 x kFeatureCount (as fitted_resnet_file builds it) the identity on raw
// features: the first Dense [I; -I], the last Dense [I, -I], every other weight and bias zero, so
// that relu(x) - relu(-x) = x (up to the float rounding of the z-score round trip).
void make_identity(nn::Model& model);

}  // namespace posemend::test
