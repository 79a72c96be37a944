// nn's index type, without Eigen: the ISA files (nn/kernels.h) use it and must not include Eigen.
#pragma once

#include <cstddef>

namespace posemend::nn {
using Index = std::ptrdiff_t;  // == Eigen::Index (static_assert in nn/tensor.h)
}
