/* libposemend: the C ABI of the posemend denoiser, for engines (Unity through P/Invoke, see
 * infer/Posemend.cs) and any C99 or C++ caller. This is the library's only public header.
 *
 * Skeleton: Kinect17, 17 joints in this order (feature layout version 1):
 *   0 waist, 1 torso, 2 collar, 3 neck, 4 head, 5 left_shoulder, 6 left_elbow, 7 left_wrist,
 *   8 right_shoulder, 9 right_elbow, 10 right_wrist, 11 left_hip, 12 left_knee, 13 left_ankle,
 *   14 right_hip, 15 right_knee, 16 right_ankle.
 * Conventions: POSEMEND_CONVENTION_NATIVE is the project's frame (right-handed, metres, y up,
 * subject facing +z, subject's left on +x); POSEMEND_CONVENTION_UNITY is its mirror in x (Unity's
 * left-handed frame, the paper's equation (1)): position (x, y, z) -> (-x, y, z), rotation
 * (x, y, z, w) -> (x, -y, -z, w). Input and output of a call use the same convention.
 *
 * Errors: every call that can fail returns a posemend_status; POSEMEND_OK is 0. On failure
 * posemend_last_error() gives a message for this thread (naming the file, argument or joint); on
 * success it is set to "". No C++ exception leaves the library; null pointers and bad sizes are
 * errors, never crashes. Output arguments are written only on success.
 *
 * Threads: a model is read-only once open and may be shared by any number of threads and
 * streams. A stream owns its state and scratch memory: one thread at a time per stream (one
 * stream per sensor per thread, its skeletons as bodies of the stream, is the intended use). Closing a model while streams made from
 * it are alive is allowed: the streams keep the model's weights until they are destroyed.
 *
 * Lifetime: handles come from posemend_model_open / posemend_stream_create and go back through
 * posemend_model_close / posemend_stream_destroy (both accept NULL). */
#ifndef POSEMEND_H
#define POSEMEND_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#  if defined(POSEMEND_BUILDING)
#    define POSEMEND_API __declspec(dllexport)
#  else
#    define POSEMEND_API __declspec(dllimport)
#  endif
#else
#  define POSEMEND_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* The ABI version: bumped whenever a struct, a signature or a call's contract below changes.
 * 9: POSEMEND_PRECISION_W8A8 (int8 weights and activations) was added. Structs and signatures
 *    are unchanged.
 * 8: POSEMEND_FILTER_MODEL (the model's own filter, configs/sensor.json's live model's One Euro
 *    since 2026-12-25; sg-causal for a model without one) was added and is the new default of
 *    posemend_options_default, so a caller of the defaults runs the filter the model was chosen
 *    with; posemend_model_filter tells which. A caller that sets options.filter explicitly gets
 *    exactly what it got before.
 * 7: posemend_model_projects_bones (whether streams and batch denoising project each estimate's
 *    bones onto the lengths seen so far, configs/sensor.json's live model since 2026-12-24; the
 *    network calls never do) was added. Structs and the other signatures are unchanged.
 * 6: posemend_model_open_precision (the network's weights as fp16, bf16 or int8, converted on
 *    open) and the enum posemend_precision were added. Structs and the other signatures are
 *    unchanged: posemend_model_open is posemend_model_open_precision with POSEMEND_PRECISION_FP32.
 * 5: more than one body per stream: posemend_stream_push_body, posemend_stream_remove_body,
 *    posemend_stream_set_body_limits, posemend_stream_body_count and the status
 *    POSEMEND_ERROR_LIMIT were added; posemend_model_hold (how a residual model's input holds an
 *    occluded position) was added; posemend_stream_push is body 0's push and
 *    posemend_stream_reset forgets every body. Structs and the other signatures are unchanged:
 *    a caller of ABI 4 that pushes one body gets exactly the output it got before.
 * 4: every formulation a .pmd holds opens (the paper's plain network, and the residual and
 *    windowed "live" models of configs/sensor.json); the model queries input_count, output_count,
 *    window, lookahead and is_residual, and posemend_model_run_inputs (rows of the network's own
 *    input width, widths checked) were added. Structs and the other signatures are unchanged:
 *    a caller of ABI 3 runs the paper's model exactly as before.
 * 3: options.apply and options.apply_threshold. 2: options.fps. */
#define POSEMEND_ABI_VERSION 9
#define POSEMEND_JOINT_COUNT 17
#define POSEMEND_FEATURE_COUNT 112 /* per pose: 16 joints (all but the waist) x (tx ty tz qx qy qz qw) */
#define POSEMEND_FEATURE_LAYOUT_VERSION 1

typedef enum posemend_status {
  POSEMEND_OK = 0,
  POSEMEND_ERROR_NULL_ARGUMENT = 1,    /* a required pointer was NULL */
  POSEMEND_ERROR_INVALID_ARGUMENT = 2, /* a bad size, option, enum value or non-finite input */
  POSEMEND_ERROR_FILE = 3,             /* the model file is missing, unreadable or invalid */
  POSEMEND_ERROR_OUT_OF_MEMORY = 4,
  POSEMEND_ERROR_INTERNAL = 5,         /* a bug in the library: please report the message */
  POSEMEND_ERROR_LIMIT = 6             /* a stream's bound was reached: a new body beyond its max_bodies (ABI 5) */
} posemend_status;

typedef enum posemend_filter {
  POSEMEND_FILTER_NONE = 0,
  POSEMEND_FILTER_SG_CAUSAL = 1, /* causal Savitzky-Golay on the network's output features */
  POSEMEND_FILTER_ONE_EURO = 2,  /* One Euro filter on the decoded positions (causal) */
  POSEMEND_FILTER_SG = 3,        /* centred Savitzky-Golay: batch calls only (a stream uses sg-causal) */
  POSEMEND_FILTER_MODEL = 4      /* the model's own filter and its parameters (posemend_model_filter; the
                                    options' sg and one_euro fields do not apply), or sg-causal with the
                                    options' sg fields when the model has none (ABI 8) */
} posemend_filter;

/* Which joints the network's estimate replaces (the others keep the input's values, before the
 * filter). (Added in ABI 3.) */
typedef enum posemend_apply {
  POSEMEND_APPLY_ALL = 0,            /* every joint (the default) */
  POSEMEND_APPLY_OCCLUDED = 1,       /* joints with confidence 0 only: tracked joints keep the sensor's values */
  POSEMEND_APPLY_LOW_CONFIDENCE = 2  /* joints with confidence below options.apply_threshold */
} posemend_apply;

/* The weights a model runs its network with (posemend_model_open_precision; ABI 6). Every
 * product accumulates in fp32 (W8A8: in int32, exactly); biases, z-scores and the residual head
 * stay fp32. */
typedef enum posemend_precision {
  POSEMEND_PRECISION_FP32 = 0, /* the artifact's weights as stored (an fp16 .pmd widened) */
  POSEMEND_PRECISION_FP16 = 1, /* IEEE half: half the bytes read per frame */
  POSEMEND_PRECISION_BF16 = 2, /* bfloat16: as fast as fp16, less accurate */
  POSEMEND_PRECISION_INT8 = 3, /* int8 with one fp32 scale per output row (max |w| / 127): a quarter */
  POSEMEND_PRECISION_W8A8 = 4  /* int8 weights as INT8, and each layer's input quantised to int8 too
                                  (one scale per vector): integer products (AVX512-VNNI, else
                                  AVX2), the same bits on every CPU (ABI 9) */
} posemend_precision;

typedef enum posemend_convention {
  POSEMEND_CONVENTION_NATIVE = 0,
  POSEMEND_CONVENTION_UNITY = 1
} posemend_convention;

/* One joint of one frame (32 bytes, no padding). position in metres; rotation the joint's global
 * unit quaternion (x, y, z, w); confidence 0 = occluded / not tracked, else (0, 1]. An occluded
 * joint's position and rotation are ignored (the model estimates it). If all 17 rotations of an
 * input frame are (0, 0, 0, 0), rotations are computed from the positions (leaves take their
 * parent's rotation). Output frames carry confidence 1 on every joint. */
typedef struct posemend_joint {
  float position[3];
  float rotation[4];
  float confidence;
} posemend_joint;

/* Options of a stream or a batch denoise. Fill with posemend_options_default, then change
 * fields; struct_size must stay sizeof(posemend_options) (it guards against a caller built with
 * another version of this header). */
typedef struct posemend_options {
  uint32_t struct_size;
  int32_t filter;              /* posemend_filter; default POSEMEND_FILTER_MODEL (ABI 8; before: SG_CAUSAL) */
  int32_t convention;          /* posemend_convention; default POSEMEND_CONVENTION_NATIVE */
  int32_t sg_window;           /* odd, >= 3; default 7 */
  int32_t sg_order;            /* in [0, sg_window - 1]; default 2 */
  int32_t apply;               /* posemend_apply; default POSEMEND_APPLY_ALL (ABI 3; was a reserved 0) */
  double one_euro_min_cutoff_hz; /* > 0; default 1 */
  double one_euro_beta;          /* >= 0; default 0 */
  double one_euro_d_cutoff_hz;   /* > 0; default 1 */
  double fps;                    /* frames per second of the frames given (One Euro's cutoffs are in
                                    Hz); 0 = the model's frame rate; default 0. (Added in ABI 2.) */
  double apply_threshold;        /* POSEMEND_APPLY_LOW_CONFIDENCE: in (0, 1]; default 0.5. (Added in ABI 3.) */
} posemend_options;

typedef struct posemend_model posemend_model;   /* opaque */
typedef struct posemend_stream posemend_stream; /* opaque */

/* ---- queries (never fail) ---- */
POSEMEND_API const char* posemend_version(void);   /* library version, e.g. "0.1.0" */
POSEMEND_API int32_t posemend_abi_version(void);   /* POSEMEND_ABI_VERSION of the library */
POSEMEND_API int32_t posemend_feature_layout_version(void);
POSEMEND_API int32_t posemend_feature_count(void); /* 112 */
POSEMEND_API int32_t posemend_joint_count(void);   /* 17 */
/* The joint's name ("waist", ...), NULL outside [0, 17). */
POSEMEND_API const char* posemend_joint_name(int32_t joint);
/* The last failed call's message on this thread, "" after a successful call. Never NULL; valid
 * until the next call on this thread. */
POSEMEND_API const char* posemend_last_error(void);
POSEMEND_API const char* posemend_status_name(posemend_status status); /* "POSEMEND_OK", ... */

/* Default options (see posemend_options). */
POSEMEND_API posemend_status posemend_options_default(posemend_options* options);

/* ---- models ---- */
/* Opens a posemend deployment artifact (.pmd, infer/artifact.h; README "Deployment artifact"),
 * which `posemend export MODEL.h5 --out MODEL.pmd [--precision fp16]` writes from a trained model:
 * any formulation (the paper's plain one-frame network, or a residual and/or windowed model; ABI
 * 4), fp32 or fp16 weights (widened to fp32 on load). An HDF5 model file (.h5) is refused with
 * POSEMEND_ERROR_FILE and that command: the library links no HDF5.
 * POSEMEND_ERROR_FILE names the file (and the byte offset or JSON path of what is wrong).
 * May be called from any thread. */
POSEMEND_API posemend_status posemend_model_open(const char* path, posemend_model** out_model);
/* posemend_model_open, then the network's weights converted to `precision` (posemend_precision)
 * for every call on the model: streams, posemend_model_run_inputs / run_features and
 * posemend_model_denoise_frames (the batch calls then run one row at a time). README "Measured"
 * gives the accuracy and latency of each. An unknown precision is POSEMEND_ERROR_INVALID_ARGUMENT
 * naming it (nothing is opened). (Added in ABI 6.) */
POSEMEND_API posemend_status posemend_model_open_precision(const char* path, int32_t precision, posemend_model** out_model);
POSEMEND_API void posemend_model_close(posemend_model* model);
/* The frame rate the model was trained at (Hz); the One Euro filter runs at this rate. */
POSEMEND_API posemend_status posemend_model_fps(const posemend_model* model, double* out_fps);

/* The model's formulation (ABI 4). The network input ROW of one frame t is K = window blocks,
 * oldest first, the frames t - K + 1 + L .. t + L (L = lookahead; 0 for every model a stream can
 * run); block k starts at float k * B, where B is 112 for a plain model and 128 for a residual
 * one: the frame's 112 features (feature layout version 1, see posemend_feature_count; for a
 * residual model the features an occlusion hides, i.e. an occluded joint's position and rotation
 * and its parent's rotation, HELD at their last observed value in the sequence, the occlusion
 * encoding until first observed; when posemend_model_hold says 1 (bone), an occluded joint's three
 * position features are instead its last observed offset from its parent joint's position
 * features added to the parent's (possibly held) position features of frame t: joint order makes
 * a parent come first; the waist, whose features are the origin, is the parent of torso and
 * hips), then, residual only, 16 visibility flags, one per joint but the
 * waist in joint order (joint 1 .. 16): 1 tracked, 0 occluded (a flag >= 0.5 counts as tracked).
 * Frames before the first of a sequence repeat the first, frames after the last the last.
 * input_count = K * B: 112 for the paper's network, 1152
 * for configs/sensor.json's (residual, K = 9). output_count is 112: the estimated features of
 * frame t (block K - 1 - L); for a residual model the residual head is applied inside the call
 * (observed features: that block's features plus a bounded correction; occluded ones: held value
 * plus a bounded offset), so the output is the estimate, never raw corrections. */
POSEMEND_API posemend_status posemend_model_input_count(const posemend_model* model, int32_t* out_count);
POSEMEND_API posemend_status posemend_model_output_count(const posemend_model* model, int32_t* out_count);
POSEMEND_API posemend_status posemend_model_window(const posemend_model* model, int32_t* out_frames);    /* K, 1 .. 64 */
POSEMEND_API posemend_status posemend_model_lookahead(const posemend_model* model, int32_t* out_frames); /* L, 0 = causal */
POSEMEND_API posemend_status posemend_model_is_residual(const posemend_model* model, int32_t* out_residual); /* 1 or 0 */
/* 0: occluded positions held at their value; 1: at their offset from the parent (bone). ABI 5.
 * 2: interp, an offline model (it has a look-ahead, so streams refuse it): bone, then every
 * occluded position observed again later interpolated between its last and next observed values. */
POSEMEND_API posemend_status posemend_model_hold(const posemend_model* model, int32_t* out_hold);
/* 1: streams and posemend_denoise project each frame's estimate onto the bone lengths the sensor
 * has shown so far (each bone's running mean over the frames that tracked both its ends; README
 * "Results: the live model"), after the joint policy, before the filter, the joints the policy
 * keeps fixed; 0: they do not. posemend_model_run_inputs and run_features return the network's
 * estimate without it: a caller who assembles rows itself applies it itself. ABI 7. */
POSEMEND_API posemend_status posemend_model_projects_bones(const posemend_model* model, int32_t* out_projects);
/* What POSEMEND_FILTER_MODEL runs with this model: sets options->filter (NONE, SG_CAUSAL or
 * ONE_EURO) and that filter's fields (sg_window and sg_order, or the three one_euro fields) to the
 * model's own filter, or to sg-causal with the options' sg fields left as they are when the model
 * has none; the other fields are untouched. options->struct_size must be set (fill it with
 * posemend_options_default first). ABI 8. */
POSEMEND_API posemend_status posemend_model_filter(const posemend_model* model, posemend_options* options);

/* The network on assembled input rows (the layout above): rows x input_count floats in, rows x
 * output_count out, row-major; in and out may be the same buffer (output rows are never wider).
 * No filter and no bone projection (posemend_model_projects_bones). rows may be 0. input_count and output_count are the caller's widths and must equal
 * the model's, else POSEMEND_ERROR_INVALID_ARGUMENT naming both. Thread-safe. (Added in ABI 4.) */
POSEMEND_API posemend_status posemend_model_run_inputs(const posemend_model* model, const float* in, size_t input_count,
                                                       float* out, size_t output_count, size_t rows);
/* The ABI 3 call, kept for the paper's network: posemend_model_run_inputs with both widths 112
 * (raw feature rows in and out). A model whose input rows are not 112 floats wide (residual or
 * windowed) is refused with POSEMEND_ERROR_INVALID_ARGUMENT naming its width and
 * posemend_model_run_inputs: the call cannot see the caller's buffers, so it never assumes them
 * wider than 112 floats a row. */
POSEMEND_API posemend_status posemend_model_run_features(const posemend_model* model, const float* in, float* out,
                                                         size_t rows);
/* A whole recording offline: frames x 17 joints in (frame-major, in options->convention), the
 * denoised frames out (same layout; in and out must not overlap). The scale is the model's
 * (first frame or running median), the filter any of posemend_filter (POSEMEND_FILTER_SG looks
 * ahead). options may be NULL (defaults). frames may be 0. Thread-safe. */
POSEMEND_API posemend_status posemend_model_denoise_frames(const posemend_model* model, const posemend_joint* in,
                                                           posemend_joint* out, size_t frames,
                                                           const posemend_options* options);

/* ---- streams: frame by frame, strictly causal, one state per body ---- */
/* The scale is the running median of the frames seen so far; POSEMEND_FILTER_SG is treated as
 * sg-causal. options may be NULL (defaults). A windowed model keeps the last K frames in a ring
 * (a residual one also holds each occluded joint's last observed features); the ring and the
 * hold start afresh, with the frame repeated K times, at the first frame after
 * posemend_stream_reset or after a frame that could not be answered, and at a frame in which no
 * joint is tracked (every confidence 0: the body was lost). A joint with confidence 0 is occluded (its flag 0, its features held); any other
 * confidence is tracked, as in `posemend stream`. A model with look-ahead (L > 0) runs offline
 * only: POSEMEND_ERROR_INVALID_ARGUMENT. */
POSEMEND_API posemend_status posemend_stream_create(const posemend_model* model, const posemend_options* options,
                                                    posemend_stream** out_stream);
POSEMEND_API void posemend_stream_destroy(posemend_stream* stream);
/* One frame of 17 joints in, the denoised frame out (in and out may be the same array). A frame
 * with a non-finite value or a confidence outside [0, 1] is rejected (the stream is unchanged).
 * The frame is body 0's: posemend_stream_push_body(stream, 0, in, out). */
POSEMEND_API posemend_status posemend_stream_push(posemend_stream* stream, const posemend_joint in[17],
                                                  posemend_joint out[17]);
/* Forgets all frames pushed, of every body (a new recording): every body's state is freed and
 * the frame clock of the body timeout restarts; the body limits are kept. */
POSEMEND_API posemend_status posemend_stream_reset(posemend_stream* stream);

/* More than one body (ABI 5). A stream keeps one state (scale median, window, hold, filter) per
 * body id, e.g. the sensor SDK's (Nuitrack's user id, Azure Kinect's k4abt body id), made at the
 * body's first frame; a body's output is exactly what a stream of its own would give on its
 * frames. A frame in which no joint is tracked restarts that body's window only.
 * Bounds, so that a stream fed ids from outside cannot grow without bound:
 *  - max_bodies (default 16, 1 .. 1024) bodies live at once: a frame of a new body beyond them
 *    is refused with POSEMEND_ERROR_LIMIT (naming the body and the bound), nothing changed;
 *  - a body with no frame among the last timeout_frames frames pushed to the stream (any body's;
 *    default 300, 0 = never) is dropped and its state freed, checked at each push, before the
 *    frame is placed. Frames, not seconds: with B bodies at F frames per second a body goes
 *    after about timeout_frames / (B F) s. A body that comes back later starts afresh.
 * A stream that is only ever given body 0 (posemend_stream_push) never drops it. */
POSEMEND_API posemend_status posemend_stream_push_body(posemend_stream* stream, uint32_t body_id, const posemend_joint in[17],
                                                       posemend_joint out[17]);
/* Frees one body's state now (it left the view); its next frame starts afresh. *out_removed (may
 * be NULL) is 1 when the body was live, 0 when it was not (not an error). */
POSEMEND_API posemend_status posemend_stream_remove_body(posemend_stream* stream, uint32_t body_id, int32_t* out_removed);
/* The bounds above. max_bodies in [1, 1024] and not below the bodies live now, timeout_frames
 * >= 0; else POSEMEND_ERROR_INVALID_ARGUMENT and the bounds are unchanged. */
POSEMEND_API posemend_status posemend_stream_set_body_limits(posemend_stream* stream, int32_t max_bodies,
                                                             int64_t timeout_frames);
/* The number of live bodies (after the last push's timeout check). */
POSEMEND_API posemend_status posemend_stream_body_count(const posemend_stream* stream, int32_t* out_count);

#ifdef __cplusplus
}
#endif

#endif /* POSEMEND_H */
