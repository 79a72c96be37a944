#include <cstdio>

#include "cli/commands.h"
#include "mocap/kinect17.h"

namespace posemend::cli {

int run_version(int /*argc*/, char** /*argv*/) {
  std::printf("posemend 0.1.0 (feature layout version %d, %d joints, %d features)\n", kFeatureLayoutVersion,
              kJointCount, kFeatureCount);
  return 0;
}

}  // namespace posemend::cli
