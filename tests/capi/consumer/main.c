/* A C99 program against the installed posemend.h: opens the model given as argv[1], streams a
 * small synthetic figure (positions only: rotations are computed from them), checks the results
 * and the error paths, and prints "consumer ok" on success (exit status 0). With argv[2] it also
 * writes every streamed value there (a frame per line: 17 x position xyz, rotation xyzw), which
 * tests/test_cross.cpp compares across platforms. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "posemend.h"

static int failures = 0;

#define CHECK(cond)                                                                   \
  do {                                                                                \
    if (!(cond)) {                                                                    \
      fprintf(stderr, "main.c:%d: check failed: %s (last error: %s)\n", __LINE__, #cond, \
              posemend_last_error());                                                 \
      ++failures;                                                                     \
    }                                                                                 \
  } while (0)

/* A standing figure (native convention: y up, facing +z, left on +x), swaying in x. */
static void figure(int frame, posemend_joint out[POSEMEND_JOINT_COUNT]) {
  static const float base[POSEMEND_JOINT_COUNT][3] = {
      {0.00f, 1.00f, 0.0f},  {0.00f, 1.20f, 0.0f},  {0.00f, 1.45f, 0.01f}, {0.00f, 1.55f, 0.01f},
      {0.00f, 1.70f, 0.03f}, {0.18f, 1.43f, 0.0f},  {0.20f, 1.15f, 0.02f}, {0.21f, 0.90f, 0.05f},
      {-0.18f, 1.43f, 0.0f}, {-0.20f, 1.15f, 0.02f}, {-0.21f, 0.90f, 0.05f}, {0.10f, 0.95f, 0.0f},
      {0.11f, 0.53f, 0.02f}, {0.11f, 0.13f, 0.0f},  {-0.10f, 0.95f, 0.0f}, {-0.11f, 0.53f, 0.02f},
      {-0.11f, 0.13f, 0.0f}};
  const float sway = 0.05f * (float)sin(0.2 * frame);
  int j;
  memset(out, 0, sizeof(posemend_joint) * POSEMEND_JOINT_COUNT);
  for (j = 0; j < POSEMEND_JOINT_COUNT; ++j) {
    out[j].position[0] = base[j][0] + sway;
    out[j].position[1] = base[j][1];
    out[j].position[2] = base[j][2];
    out[j].confidence = 1.0f;
  }
}

int main(int argc, char** argv) {
  posemend_model* model = NULL;
  posemend_stream* stream = NULL;
  posemend_options options;
  posemend_joint in[POSEMEND_JOINT_COUNT], out[POSEMEND_JOINT_COUNT], out7[POSEMEND_JOINT_COUNT];
  float features[2 * POSEMEND_FEATURE_COUNT];
  int f, j, k;
  double fps = 0;
  double checksum = 0; /* sum of every streamed position: compared across CPUs by test_capi */
  FILE* values = NULL;  /* argv[2]: every streamed value */

  if (argc != 2 && argc != 3) {
    fprintf(stderr, "usage: consumer MODEL.pmd [VALUES.txt]\n");
    return 2;
  }
  if (argc == 3 && (values = fopen(argv[2], "w")) == NULL) {
    fprintf(stderr, "consumer: cannot write %s\n", argv[2]);
    return 2;
  }
  CHECK(posemend_abi_version() == POSEMEND_ABI_VERSION);
  CHECK(posemend_joint_count() == 17 && posemend_feature_count() == 112);
  CHECK(strcmp(posemend_joint_name(0), "waist") == 0);
  printf("libposemend %s\n", posemend_version());

  CHECK(posemend_model_open("/nonexistent/model.pmd", &model) == POSEMEND_ERROR_FILE);
  CHECK(model == NULL);
  CHECK(strstr(posemend_last_error(), "/nonexistent/model.pmd") != NULL);

  CHECK(posemend_model_open(argv[1], &model) == POSEMEND_OK);
  if (model == NULL) return 1;
  CHECK(posemend_model_fps(model, &fps) == POSEMEND_OK && fps > 0);
  CHECK(posemend_options_default(&options) == POSEMEND_OK);
  options.filter = POSEMEND_FILTER_ONE_EURO;
  CHECK(posemend_stream_create(model, &options, &stream) == POSEMEND_OK);
  CHECK(posemend_stream_push(NULL, in, out) == POSEMEND_ERROR_NULL_ARGUMENT);
  for (f = 0; f < 30 && stream != NULL; ++f) {
    figure(f, in);
    CHECK(posemend_stream_push(stream, in, out) == POSEMEND_OK);
    for (j = 0; j < POSEMEND_JOINT_COUNT; ++j) {
      for (k = 0; k < 3; ++k) {
        CHECK(isfinite(out[j].position[k]));
        checksum += out[j].position[k];
        if (values != NULL) fprintf(values, "%.9g ", out[j].position[k]);
      }
      for (k = 0; k < 4 && values != NULL; ++k) fprintf(values, "%.9g ", out[j].rotation[k]);
    }
    if (values != NULL) fputc('\n', values);
  }
  if (values != NULL && fclose(values) != 0) {
    fprintf(stderr, "consumer: write to %s failed\n", argv[2]);
    ++failures;
  }
  CHECK(posemend_stream_reset(stream) == POSEMEND_OK);
  /* Two bodies (ABI 5): a new body's first frame gives what body 0's first gives; a third body
   * beyond a cap of 2 is refused. */
  figure(0, in);
  CHECK(posemend_stream_push(stream, in, out) == POSEMEND_OK);
  CHECK(posemend_stream_push_body(stream, 7, in, out7) == POSEMEND_OK);
  CHECK(memcmp(out, out7, sizeof out) == 0);
  CHECK(posemend_stream_set_body_limits(stream, 2, 0) == POSEMEND_OK);
  CHECK(posemend_stream_push_body(stream, 8, in, out7) == POSEMEND_ERROR_LIMIT);
  posemend_stream_destroy(stream);

  memset(features, 0, sizeof features);
  CHECK(posemend_model_run_features(model, features, features, 2) == POSEMEND_OK);
  CHECK(isfinite(features[0]) && isfinite(features[2 * POSEMEND_FEATURE_COUNT - 1]));
  CHECK(posemend_model_run_features(model, NULL, features, 2) == POSEMEND_ERROR_NULL_ARGUMENT);
  posemend_model_close(model);

  if (failures != 0) {
    fprintf(stderr, "%d checks failed\n", failures);
    return 1;
  }
  printf("consumer positions sum %.9g\n", checksum);
  printf("consumer ok: 30 frames streamed\n");
  return 0;
}
