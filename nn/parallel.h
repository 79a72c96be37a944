// Internal: a static OpenMP loop over [0, n) that compiles to a serial loop without OpenMP.
// Every use partitions work so that each output element is computed by exactly one iteration in
// a fixed order, so results do not depend on the thread count.
#pragma once

#include "nn/tensor.h"

namespace posemend::nn::detail {

template <class F>
void parallel_for(Index n, bool parallel, const F& f) {
#ifdef _OPENMP
#pragma omp parallel for schedule(static) if (parallel && n > 1)
  for (Index i = 0; i < n; ++i) f(i);
#else
  (void)parallel;
  for (Index i = 0; i < n; ++i) f(i);
#endif
}

// Worth a parallel region: enough elements that the fork/join (~ a few microseconds) is hidden.
inline bool worth_threads(Index elements) { return elements >= 32768; }

}  // namespace posemend::nn::detail
