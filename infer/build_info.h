// What this build was made from, as every model file records it (save_model, infer/model_file.h).
#pragma once

#include <string_view>

namespace posemend {

// `git describe --always --dirty` of the source at build time, or "unknown" when the source was
// not a git checkout (cmake/GitRevision.cmake; refreshed on every build). save_model records it
// in the training attribute as "git_revision" unless the model already names one (a model
// re-saved keeps the revision it was trained with).
std::string_view build_git_revision();

}  // namespace posemend
