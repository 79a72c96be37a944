// The checkpoint's run state (the `state` attribute of RUN/checkpoint.h5, JSON), decoded and
// checked as `train --resume` does (train/trainer.h check_checkpoint_state). The run's config is
// the fixed string "fuzz-config": the seeds (tests/data/fuzz/checkpoint/) carry it, so that the
// fuzzer gets past the config comparison to the fields.
#include "fuzz/fuzz_common.h"
#include "train/trainer.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace posemend;
  const std::string text(fuzz::as_text(data, size));
  if (fuzz::json_nesting_depth(text) > fuzz::kMaxJsonDepth) return 0;
  fuzz::rejecting_input_errors([&] { check_checkpoint_state(text, "checkpoint.h5", "fuzz-config"); });
  return 0;
}
