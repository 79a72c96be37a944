// The default model: the live model that ships in the repository as a deployment artifact
// (models/live.pmd, its card models/MODEL_CARD.md; scripts/train_default.sh makes
// it), used by `posemend denoise` and `posemend stream` when no --model is given.
//
// Where it is looked for, in order (the first rule that applies decides):
//  1. $POSEMEND_MODEL, when set and not empty: that file, and only that one (a set variable that
//     names a missing file is an error, never silently passed over);
//  2. the installed copy: `cmake --install` puts it in DATADIR/posemend/ (share/posemend/live.pmd),
//     found relative to the running executable (bin/../share/posemend, so a moved prefix still
//     works) and then at the configured prefix;
//  3. the source tree's copy, models/live.pmd of the checkout the tool was built from.
// None found: an InputError that lists every place tried and says how to give one.
//
// Part of posemend_infer (the tools' side): the paths are the build's, not an engine's.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace posemend {

inline constexpr const char* kDefaultModelEnv = "POSEMEND_MODEL";
inline constexpr const char* kDefaultModelFile = "live.pmd";

// The places rule 1-3 look in; default_model_search() fills them for this build and process.
struct DefaultModelSearch {
  std::string env_value;                        // $POSEMEND_MODEL ("" = unset or empty)
  std::vector<std::filesystem::path> installed;  // candidate files, in order
  std::filesystem::path source;                  // the source tree's file ("" = none)
};

DefaultModelSearch default_model_search();

// Which file the rules pick, and by which rule (for the message a command prints).
struct DefaultModel {
  std::string path;
  std::string origin;  // "$POSEMEND_MODEL", "installed" or "source tree"
};

// The file the rules above pick from `search`; InputError when none exists.
DefaultModel resolve_default_model(const DefaultModelSearch& search);

// resolve_default_model(default_model_search()).
DefaultModel default_model();

}  // namespace posemend
