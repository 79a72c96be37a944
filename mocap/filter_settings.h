// The temporal filter after the network, as one typed setting: which filter, and the parameters
// of each. The defaults are the paper's (mocap/savgol.h) and the One Euro filter's
// (mocap/filters.h); JSON and command-line glue read into this type and call validate().
#pragma once

#include "core/enum_names.h"
#include "mocap/filters.h"
#include "mocap/savgol.h"

namespace posemend {

// sg: centred Savitzky-Golay on the network's output features (the paper, section 3.2.5;
// offline); sg-causal: its causal form (live, no delay); one-euro: the One Euro filter on the
// decoded world positions (causal).
struct FilterSettings {
  enum class Kind { kNone, kSg, kSgCausal, kOneEuro };
  Kind kind = Kind::kNone;
  int sg_window = kDefaultSavgolWindow;
  int sg_order = kDefaultSavgolOrder;
  OneEuroParams one_euro;
  // Throws std::invalid_argument: the Savitzky-Golay window and order (validate_savgol, whatever
  // the kind, so that a bad option is refused before it matters) and the One Euro parameters
  // (OneEuroParams::validate).
  void validate() const;
};

inline constexpr EnumNames<FilterSettings::Kind, 4> kFilterNames{"filter", {"none", "sg", "sg-causal", "one-euro"}};

}  // namespace posemend
