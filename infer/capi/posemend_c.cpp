// The C ABI of infer/posemend.h over Denoiser and StreamBodies (infer/denoiser.h,
// infer/stream_bodies.h: one StreamDenoiser per body). Every entry
// point runs its body inside guarded(), which turns any C++ exception into a status and the
// thread's last-error text: nothing throws across the boundary.
#include "infer/posemend.h"

#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/error.h"
#include "infer/artifact.h"
#include "infer/denoiser.h"
#include "infer/stream_bodies.h"
#include "mocap/pose_csv.h"
#include "mocap/retarget.h"

#ifndef POSEMEND_VERSION_STRING
#define POSEMEND_VERSION_STRING "unknown"
#endif

// The handles. A stream holds the model's Denoiser by shared_ptr, so closing the model first
// is safe.
struct posemend_model {
  std::shared_ptr<const posemend::Denoiser> denoiser;
};

struct posemend_stream {
  std::shared_ptr<const posemend::Denoiser> denoiser;
  bool unity = false;
  std::unique_ptr<posemend::StreamBodies> bodies;
  posemend::PoseSequence one;  // scratch: one frame, for rotations from positions
  std::array<posemend::Vec3, posemend::kJointCount> pos_in{}, pos_out{};
  std::array<posemend::Quat, posemend::kJointCount> rot_in{}, rot_out{};
  std::array<float, posemend::kJointCount> conf_in{};
};

namespace {

using namespace posemend;

static_assert(sizeof(posemend_joint) == 32, "posemend_joint is 8 packed floats");
static_assert(POSEMEND_JOINT_COUNT == kJointCount && POSEMEND_FEATURE_COUNT == kFeatureCount &&
                  POSEMEND_FEATURE_LAYOUT_VERSION == kFeatureLayoutVersion,
              "posemend.h agrees with mocap/kinect17.h");

thread_local std::string t_last_error;

// An error the library reports itself: a status and its text.
struct ApiError {
  posemend_status status;
  std::string message;
};

[[noreturn]] void fail(posemend_status status, std::string message) { throw ApiError{status, std::move(message)}; }

void require(const void* p, const char* function, const char* argument) {
  if (p == nullptr) fail(POSEMEND_ERROR_NULL_ARGUMENT, std::string(function) + ": " + argument + " is NULL");
}

template <class F>
posemend_status guarded(const char* function, F&& body) noexcept {
  try {
    body();
    t_last_error.clear();
    return POSEMEND_OK;
  } catch (const ApiError& e) {
    t_last_error = e.message;
    return e.status;
  } catch (const StreamBodyLimitError& e) {
    t_last_error = std::string(function) + ": " + e.what();
    return POSEMEND_ERROR_LIMIT;
  } catch (const InputError& e) {  // bad model file: the text names the file and object
    t_last_error = std::string(function) + ": " + e.what();
    return POSEMEND_ERROR_FILE;
  } catch (const std::invalid_argument& e) {
    t_last_error = std::string(function) + ": " + e.what();
    return POSEMEND_ERROR_INVALID_ARGUMENT;
  } catch (const std::bad_alloc&) {
    t_last_error = std::string(function) + ": out of memory";
    return POSEMEND_ERROR_OUT_OF_MEMORY;
  } catch (const std::exception& e) {
    try {
      t_last_error = std::string(function) + ": internal error: " + e.what();
    } catch (...) {
    }
    return POSEMEND_ERROR_INTERNAL;
  } catch (...) {
    try {
      t_last_error = std::string(function) + ": internal error: unknown exception";
    } catch (...) {
    }
    return POSEMEND_ERROR_INTERNAL;
  }
}

// Checked options into FilterSettings (null: defaults).
struct ResolvedOptions {
  FilterSettings filter;
  bool model_filter = false;  // POSEMEND_FILTER_MODEL: `filter` is the fallback (sg-causal) for a model without its own
  JointPolicy policy;
  bool unity = false;
  double fps = 0;  // 0: the model's
};

posemend_options default_options() {
  posemend_options o{};
  o.struct_size = sizeof(posemend_options);
  o.filter = POSEMEND_FILTER_MODEL;
  o.convention = POSEMEND_CONVENTION_NATIVE;
  const FilterSettings d;
  o.sg_window = d.sg_window;
  o.sg_order = d.sg_order;
  o.one_euro_min_cutoff_hz = d.one_euro.min_cutoff_hz;
  o.one_euro_beta = d.one_euro.beta;
  o.one_euro_d_cutoff_hz = d.one_euro.d_cutoff_hz;
  o.fps = 0;
  o.apply = POSEMEND_APPLY_ALL;
  o.apply_threshold = JointPolicy{}.threshold;
  return o;
}

ResolvedOptions resolve(const posemend_options* given, const char* function) {
  const posemend_options o = given != nullptr ? *given : default_options();
  const std::string f = std::string(function) + ": options.";
  auto bad = [&](const std::string& what) { fail(POSEMEND_ERROR_INVALID_ARGUMENT, f + what); };
  if (o.struct_size != sizeof(posemend_options))
    bad("struct_size is " + std::to_string(o.struct_size) + ", expected " + std::to_string(sizeof(posemend_options)) +
        " (fill the options with posemend_options_default)");
  ResolvedOptions r;
  switch (o.filter) {
    case POSEMEND_FILTER_NONE: r.filter.kind = FilterSettings::Kind::kNone; break;
    case POSEMEND_FILTER_SG_CAUSAL: r.filter.kind = FilterSettings::Kind::kSgCausal; break;
    case POSEMEND_FILTER_ONE_EURO: r.filter.kind = FilterSettings::Kind::kOneEuro; break;
    case POSEMEND_FILTER_SG: r.filter.kind = FilterSettings::Kind::kSg; break;
    case POSEMEND_FILTER_MODEL:
      r.filter.kind = FilterSettings::Kind::kSgCausal;
      r.model_filter = true;
      break;
    default: bad("filter is " + std::to_string(o.filter) + ", expected 0 (none), 1 (sg-causal), 2 (one-euro), 3 (sg) or 4 (the model's)");
  }
  if (o.convention != POSEMEND_CONVENTION_NATIVE && o.convention != POSEMEND_CONVENTION_UNITY)
    bad("convention is " + std::to_string(o.convention) + ", expected 0 (native) or 1 (unity)");
  r.unity = o.convention == POSEMEND_CONVENTION_UNITY;
  r.filter.sg_window = o.sg_window;
  r.filter.sg_order = o.sg_order;
  r.filter.one_euro = {o.one_euro_min_cutoff_hz, o.one_euro_beta, o.one_euro_d_cutoff_hz};
  // The filter settings' own checks (the two parts of FilterSettings::validate), each message
  // prefixed with the options it is about.
  try {
    validate_savgol(r.filter.sg_window, r.filter.sg_order);
  } catch (const std::invalid_argument& e) {
    bad(std::string("sg_window/sg_order: ") + e.what());
  }
  try {
    r.filter.one_euro.validate();
  } catch (const std::invalid_argument& e) {
    bad(std::string("one_euro_*: ") + e.what());
  }
  if (!(o.fps >= 0) || !std::isfinite(o.fps)) bad("fps must be a finite number >= 0 (0 = the model's frame rate)");
  r.fps = o.fps;
  switch (o.apply) {
    case POSEMEND_APPLY_ALL: r.policy.kind = JointPolicy::Kind::kAll; break;
    case POSEMEND_APPLY_OCCLUDED: r.policy.kind = JointPolicy::Kind::kOccluded; break;
    case POSEMEND_APPLY_LOW_CONFIDENCE: r.policy.kind = JointPolicy::Kind::kLowConfidence; break;
    default: bad("apply is " + std::to_string(o.apply) + ", expected 0 (all), 1 (occluded) or 2 (low-confidence)");
  }
  r.policy.threshold = o.apply_threshold;
  try {
    r.policy.validate();
  } catch (const std::invalid_argument& e) {
    bad(std::string("apply_threshold: ") + e.what());
  }
  return r;
}

// The filter a call runs with `den`: the options' own, or (POSEMEND_FILTER_MODEL) the model's.
FilterSettings filter_for(const ResolvedOptions& o, const Denoiser& den) {
  return o.model_filter ? den.formulation().filter_or(o.filter) : o.filter;
}

// Checks one input frame: finite values, confidence in [0, 1]. Returns true when every rotation
// is (0, 0, 0, 0) (rotations to be computed from the positions).
bool check_frame(const posemend_joint* in, const char* function, std::size_t frame) {
  bool all_zero = true;
  for (int j = 0; j < kJointCount; ++j) {
    const posemend_joint& p = in[j];
    auto where = [&] {
      return std::string(function) + ": frame " + std::to_string(frame) + ", joint " + std::to_string(j) + " (" +
             std::string(kJointNames[static_cast<std::size_t>(j)]) + "): ";
    };
    for (float v : p.position)
      if (!std::isfinite(v)) fail(POSEMEND_ERROR_INVALID_ARGUMENT, where() + "position is not finite");
    for (float v : p.rotation) {
      if (!std::isfinite(v)) fail(POSEMEND_ERROR_INVALID_ARGUMENT, where() + "rotation is not finite");
      if (v != 0.0f) all_zero = false;
    }
    if (!(p.confidence >= 0.0f && p.confidence <= 1.0f))
      fail(POSEMEND_ERROR_INVALID_ARGUMENT, where() + "confidence " + std::to_string(p.confidence) + " is outside [0, 1]");
  }
  return all_zero;
}

Vec3 to_vec(const float* p, bool unity) {
  const Vec3 v(static_cast<double>(p[0]), static_cast<double>(p[1]), static_cast<double>(p[2]));
  return unity ? mirror_x(v) : v;
}
Quat to_quat(const float* q, bool unity) {
  const Quat r(static_cast<double>(q[3]), static_cast<double>(q[0]), static_cast<double>(q[1]), static_cast<double>(q[2]));
  return unity ? mirror_x(r) : r;
}
void write_joint(const Vec3& pos, const Quat& rot, bool unity, posemend_joint& out) {
  const Vec3 p = unity ? mirror_x(pos) : pos;
  const Quat q = unity ? mirror_x(rot) : rot;
  for (int c = 0; c < 3; ++c) out.position[c] = static_cast<float>(p[c]);
  out.rotation[0] = static_cast<float>(q.x());
  out.rotation[1] = static_cast<float>(q.y());
  out.rotation[2] = static_cast<float>(q.z());
  out.rotation[3] = static_cast<float>(q.w());
  out.confidence = 1.0f;
}

// One formulation number of a model into *out (the queries below).
template <class Get>
posemend_status model_query(const char* fn, const posemend_model* model, int32_t* out, Get get) {
  return guarded(fn, [&] {
    require(model, fn, "model");
    require(out, fn, "out");
    *out = static_cast<int32_t>(get(model->denoiser->formulation()));
  });
}

// posemend_model_run_inputs's body, `fn` naming the entry point in messages.
void run_inputs(const char* fn, const posemend_model* model, const float* in, std::size_t input_count, float* out,
                std::size_t output_count, std::size_t rows) {
  require(model, fn, "model");
  const Formulation& f = model->denoiser->formulation();
  const auto want_in = static_cast<std::size_t>(f.inputs());
  if (input_count != want_in || output_count != static_cast<std::size_t>(kFeatureCount))
    fail(POSEMEND_ERROR_INVALID_ARGUMENT,
         std::string(fn) + ": rows of " + std::to_string(input_count) + " inputs and " + std::to_string(output_count) +
             " outputs given; the model (" + f.describe() + ") takes rows of " + std::to_string(want_in) + " inputs and gives " +
             std::to_string(kFeatureCount) + " outputs (posemend_model_input_count, posemend_model_output_count; " +
             "posemend_model_run_inputs takes any width)");
  if (rows == 0) return;
  require(in, fn, "in");
  require(out, fn, "out");
  const std::size_t limit = static_cast<std::size_t>(-1) / sizeof(float) / want_in;
  if (rows > limit) fail(POSEMEND_ERROR_INVALID_ARGUMENT, std::string(fn) + ": rows " + std::to_string(rows) + " is too large");
  nn::Workspace ws;
  model->denoiser->run_features(std::span<const float>(in, rows * want_in), std::span<float>(out, rows * output_count), ws);
}

}  // namespace

extern "C" {

const char* posemend_version(void) { return POSEMEND_VERSION_STRING; }
int32_t posemend_abi_version(void) { return POSEMEND_ABI_VERSION; }
int32_t posemend_feature_layout_version(void) { return kFeatureLayoutVersion; }
int32_t posemend_feature_count(void) { return kFeatureCount; }
int32_t posemend_joint_count(void) { return kJointCount; }
const char* posemend_joint_name(int32_t joint) {
  // kJointNames are string_views of literals: NUL-terminated.
  return joint >= 0 && joint < kJointCount ? kJointNames[static_cast<std::size_t>(joint)].data() : nullptr;
}
const char* posemend_last_error(void) { return t_last_error.c_str(); }

const char* posemend_status_name(posemend_status status) {
  switch (status) {
    case POSEMEND_OK: return "POSEMEND_OK";
    case POSEMEND_ERROR_NULL_ARGUMENT: return "POSEMEND_ERROR_NULL_ARGUMENT";
    case POSEMEND_ERROR_INVALID_ARGUMENT: return "POSEMEND_ERROR_INVALID_ARGUMENT";
    case POSEMEND_ERROR_FILE: return "POSEMEND_ERROR_FILE";
    case POSEMEND_ERROR_OUT_OF_MEMORY: return "POSEMEND_ERROR_OUT_OF_MEMORY";
    case POSEMEND_ERROR_INTERNAL: return "POSEMEND_ERROR_INTERNAL";
    case POSEMEND_ERROR_LIMIT: return "POSEMEND_ERROR_LIMIT";
  }
  return "unknown posemend_status";
}

posemend_status posemend_options_default(posemend_options* options) {
  return guarded("posemend_options_default", [&] {
    require(options, "posemend_options_default", "options");
    *options = default_options();
  });
}

namespace {
// The library's precision numbers (posemend_precision) as the Denoiser's.
WeightPrecision weight_precision(std::int32_t precision) {
  switch (precision) {
    case POSEMEND_PRECISION_FP32:
      return WeightPrecision::kFp32;
    case POSEMEND_PRECISION_FP16:
      return WeightPrecision::kFp16;
    case POSEMEND_PRECISION_BF16:
      return WeightPrecision::kBf16;
    case POSEMEND_PRECISION_INT8:
      return WeightPrecision::kInt8;
    case POSEMEND_PRECISION_W8A8:
      return WeightPrecision::kW8a8;
    default:
      fail(POSEMEND_ERROR_INVALID_ARGUMENT, "posemend_model_open_precision: precision " + std::to_string(precision) +
                                                " is not a posemend_precision (0 fp32, 1 fp16, 2 bf16, 3 int8, 4 w8a8)");
  }
}

posemend_status open_model(const char* function, const char* path, std::int32_t precision, posemend_model** out_model) {
  return guarded(function, [&] {
    require(path, function, "path");
    require(out_model, function, "out_model");
    const WeightPrecision weights = weight_precision(precision);
    auto m = std::make_unique<posemend_model>();
    // A deployment artifact (infer/artifact.h); an HDF5 model file is refused with the export
    // command that converts it (this library links no HDF5).
    // Every formulation (ABI 4): Denoiser and StreamDenoiser run the window, the hold and the head.
    m->denoiser = std::make_shared<const Denoiser>(read_artifact(path), weights, WeightUse::kEverywhere);
    *out_model = m.release();
  });
}
}  // namespace

posemend_status posemend_model_open(const char* path, posemend_model** out_model) {
  return open_model("posemend_model_open", path, POSEMEND_PRECISION_FP32, out_model);
}

posemend_status posemend_model_open_precision(const char* path, int32_t precision, posemend_model** out_model) {
  return open_model("posemend_model_open_precision", path, precision, out_model);
}

void posemend_model_close(posemend_model* model) { delete model; }

posemend_status posemend_model_fps(const posemend_model* model, double* out_fps) {
  return guarded("posemend_model_fps", [&] {
    require(model, "posemend_model_fps", "model");
    require(out_fps, "posemend_model_fps", "out_fps");
    *out_fps = model->denoiser->fps();
  });
}

posemend_status posemend_model_input_count(const posemend_model* model, int32_t* out) {
  return model_query("posemend_model_input_count", model, out, [](const Formulation& f) { return f.inputs(); });
}
posemend_status posemend_model_output_count(const posemend_model* model, int32_t* out) {
  return model_query("posemend_model_output_count", model, out, [](const Formulation&) { return kFeatureCount; });
}
posemend_status posemend_model_window(const posemend_model* model, int32_t* out) {
  return model_query("posemend_model_window", model, out, [](const Formulation& f) { return f.window; });
}
posemend_status posemend_model_lookahead(const posemend_model* model, int32_t* out) {
  return model_query("posemend_model_lookahead", model, out, [](const Formulation& f) { return f.lookahead; });
}
posemend_status posemend_model_is_residual(const posemend_model* model, int32_t* out) {
  return model_query("posemend_model_is_residual", model, out, [](const Formulation& f) { return f.residual() ? 1 : 0; });
}
posemend_status posemend_model_hold(const posemend_model* model, int32_t* out) {
  return model_query("posemend_model_hold", model, out, [](const Formulation& f) {
    return f.hold == Formulation::Hold::kBone ? 1 : f.hold == Formulation::Hold::kInterp ? 2 : 0;
  });
}
posemend_status posemend_model_projects_bones(const posemend_model* model, int32_t* out) {
  return model_query("posemend_model_projects_bones", model, out, [](const Formulation& f) { return f.project_bones ? 1 : 0; });
}

posemend_status posemend_model_filter(const posemend_model* model, posemend_options* options) {
  return guarded("posemend_model_filter", [&] {
    const char* fn = "posemend_model_filter";
    require(model, fn, "model");
    require(options, fn, "options");
    if (options->struct_size != sizeof(posemend_options))
      fail(POSEMEND_ERROR_INVALID_ARGUMENT, std::string(fn) + ": options.struct_size is " + std::to_string(options->struct_size) + ", expected " +
                                                std::to_string(sizeof(posemend_options)) + " (fill the options with posemend_options_default)");
    const FilterSettings& f = model->denoiser->formulation().filter;
    switch (f.kind) {
      case FilterSettings::Kind::kOneEuro:
        options->filter = POSEMEND_FILTER_ONE_EURO;
        options->one_euro_min_cutoff_hz = f.one_euro.min_cutoff_hz;
        options->one_euro_beta = f.one_euro.beta;
        options->one_euro_d_cutoff_hz = f.one_euro.d_cutoff_hz;
        break;
      case FilterSettings::Kind::kSgCausal:
        options->filter = POSEMEND_FILTER_SG_CAUSAL;
        options->sg_window = f.sg_window;
        options->sg_order = f.sg_order;
        break;
      default: options->filter = POSEMEND_FILTER_SG_CAUSAL;  // none of its own (a formulation's filter is causal)
    }
  });
}

posemend_status posemend_model_run_inputs(const posemend_model* model, const float* in, size_t input_count, float* out,
                                          size_t output_count, size_t rows) {
  return guarded("posemend_model_run_inputs",
                 [&] { run_inputs("posemend_model_run_inputs", model, in, input_count, out, output_count, rows); });
}

posemend_status posemend_model_run_features(const posemend_model* model, const float* in, float* out, size_t rows) {
  return guarded("posemend_model_run_features", [&] {
    const char* fn = "posemend_model_run_features";
    require(model, fn, "model");
    if (model->denoiser->formulation().inputs() != kFeatureCount)
      fail(POSEMEND_ERROR_INVALID_ARGUMENT, std::string(fn) + ": the model (" + model->denoiser->formulation().describe() +
                                                ") takes rows of " + std::to_string(model->denoiser->formulation().inputs()) +
                                                " inputs, not 112 features: use posemend_model_run_inputs with that width");
    run_inputs(fn, model, in, kFeatureCount, out, kFeatureCount, rows);
  });
}

posemend_status posemend_model_denoise_frames(const posemend_model* model, const posemend_joint* in, posemend_joint* out,
                                              size_t frames, const posemend_options* options) {
  return guarded("posemend_model_denoise_frames", [&] {
    const char* fn = "posemend_model_denoise_frames";
    require(model, fn, "model");
    const ResolvedOptions o = resolve(options, fn);
    if (frames == 0) return;
    require(in, fn, "in");
    require(out, fn, "out");
    if (frames > static_cast<std::size_t>(1) << 28)
      fail(POSEMEND_ERROR_INVALID_ARGUMENT, std::string(fn) + ": frames " + std::to_string(frames) + " is too large");
    const std::size_t joints = frames * kJointCount;
    if (in < out + joints && out < in + joints)
      fail(POSEMEND_ERROR_INVALID_ARGUMENT, std::string(fn) + ": in and out overlap");
    PoseSequence seq;
    seq.fps = o.fps > 0 ? o.fps : model->denoiser->fps();
    seq.resize(static_cast<int>(frames));
    bool any_without_rotations = false;
    std::vector<std::uint8_t> from_positions(frames, 0);
    for (std::size_t f = 0; f < frames; ++f) {
      from_positions[f] = check_frame(in + f * kJointCount, fn, f) ? 1 : 0;
      any_without_rotations = any_without_rotations || from_positions[f] != 0;
      for (std::size_t j = 0; j < static_cast<std::size_t>(kJointCount); ++j) {
        const posemend_joint& p = in[f * kJointCount + j];
        seq.position_m[f * kJointCount + j] = to_vec(p.position, o.unity);
        seq.rotation[f * kJointCount + j] = to_quat(p.rotation, o.unity);
        seq.confidence[f * kJointCount + j] = p.confidence;
      }
    }
    if (any_without_rotations) {
      // Rotations from positions for the frames that gave none (computed over the whole
      // sequence, then kept only where asked: the computation is per frame).
      PoseSequence derived = seq;
      rotations_from_positions(derived);
      for (std::size_t f = 0; f < frames; ++f)
        if (from_positions[f] != 0)
          std::copy(derived.rotation.begin() + static_cast<std::ptrdiff_t>(f * kJointCount),
                    derived.rotation.begin() + static_cast<std::ptrdiff_t>((f + 1) * kJointCount),
                    seq.rotation.begin() + static_cast<std::ptrdiff_t>(f * kJointCount));
    }
    const PoseSequence result = model->denoiser->denoise(seq, filter_for(o, *model->denoiser), nullptr, o.policy);
    for (std::size_t i = 0; i < joints; ++i) write_joint(result.position_m[i], result.rotation[i], o.unity, out[i]);
  });
}

posemend_status posemend_stream_create(const posemend_model* model, const posemend_options* options,
                                       posemend_stream** out_stream) {
  return guarded("posemend_stream_create", [&] {
    const char* fn = "posemend_stream_create";
    require(model, fn, "model");
    require(out_stream, fn, "out_stream");
    const ResolvedOptions o = resolve(options, fn);
    auto s = std::make_unique<posemend_stream>();
    s->denoiser = model->denoiser;
    s->unity = o.unity;
    s->bodies = std::make_unique<StreamBodies>(*s->denoiser, filter_for(o, *s->denoiser), o.fps, o.policy);
    s->one.fps = s->denoiser->fps();
    s->one.resize(1);
    *out_stream = s.release();
  });
}

void posemend_stream_destroy(posemend_stream* stream) { delete stream; }

}  // extern "C"

namespace {

// posemend_stream_push and posemend_stream_push_body, `fn` naming the entry point in messages.
void stream_push(const char* fn, posemend_stream* stream, std::uint32_t body, const posemend_joint* in, posemend_joint* out) {
  require(stream, fn, "stream");
  require(in, fn, "in");
  require(out, fn, "out");
  posemend_stream& s = *stream;
  const bool from_positions = check_frame(in, fn, 0);
  for (std::size_t j = 0; j < static_cast<std::size_t>(kJointCount); ++j) {
    s.pos_in[j] = to_vec(in[j].position, s.unity);
    s.rot_in[j] = to_quat(in[j].rotation, s.unity);
    s.conf_in[j] = in[j].confidence;
  }
  if (from_positions) {
    std::copy(s.pos_in.begin(), s.pos_in.end(), s.one.position_m.begin());
    std::copy(s.conf_in.begin(), s.conf_in.end(), s.one.confidence.begin());
    rotations_from_positions(s.one);
    std::copy(s.one.rotation.begin(), s.one.rotation.end(), s.rot_in.begin());
  }
  s.bodies->push(body, s.pos_in.data(), s.rot_in.data(), s.conf_in.data(), s.pos_out.data(), s.rot_out.data());
  s.bodies->take_expired();  // the C ABI does not report them (posemend_stream_body_count counts)
  for (std::size_t j = 0; j < static_cast<std::size_t>(kJointCount); ++j) write_joint(s.pos_out[j], s.rot_out[j], s.unity, out[j]);
}

}  // namespace

extern "C" {

posemend_status posemend_stream_push(posemend_stream* stream, const posemend_joint in[17], posemend_joint out[17]) {
  return guarded("posemend_stream_push", [&] { stream_push("posemend_stream_push", stream, 0, in, out); });
}

posemend_status posemend_stream_push_body(posemend_stream* stream, uint32_t body_id, const posemend_joint in[17],
                                          posemend_joint out[17]) {
  return guarded("posemend_stream_push_body", [&] { stream_push("posemend_stream_push_body", stream, body_id, in, out); });
}

posemend_status posemend_stream_reset(posemend_stream* stream) {
  return guarded("posemend_stream_reset", [&] {
    require(stream, "posemend_stream_reset", "stream");
    stream->bodies->reset();
  });
}

posemend_status posemend_stream_remove_body(posemend_stream* stream, uint32_t body_id, int32_t* out_removed) {
  return guarded("posemend_stream_remove_body", [&] {
    require(stream, "posemend_stream_remove_body", "stream");
    const bool removed = stream->bodies->remove(body_id);
    if (out_removed != nullptr) *out_removed = removed ? 1 : 0;
  });
}

posemend_status posemend_stream_set_body_limits(posemend_stream* stream, int32_t max_bodies, int64_t timeout_frames) {
  return guarded("posemend_stream_set_body_limits", [&] {
    const char* fn = "posemend_stream_set_body_limits";
    require(stream, fn, "stream");
    StreamBodyLimits limits;
    limits.max_bodies = max_bodies;
    limits.timeout_frames = timeout_frames;
    try {
      stream->bodies->set_limits(limits);
    } catch (const std::invalid_argument& e) {
      fail(POSEMEND_ERROR_INVALID_ARGUMENT, std::string(fn) + ": " + e.what());
    }
  });
}

posemend_status posemend_stream_body_count(const posemend_stream* stream, int32_t* out_count) {
  return guarded("posemend_stream_body_count", [&] {
    require(stream, "posemend_stream_body_count", "stream");
    require(out_count, "posemend_stream_body_count", "out_count");
    *out_count = stream->bodies->live();
  });
}

}  // extern "C"
