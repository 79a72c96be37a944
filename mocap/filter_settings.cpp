#include "mocap/filter_settings.h"

namespace posemend {

void FilterSettings::validate() const {
  kFilterNames.name(kind);
  validate_savgol(sg_window, sg_order);
  one_euro.validate();
}

}  // namespace posemend
