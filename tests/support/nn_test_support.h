// Helpers of the nn/ tests: random matrices and running code with a given thread count.
#pragma once

#include <random>

#include "nn/tensor.h"
#include "nn/threads.h"

namespace posemend::test {

// rows x cols, entries uniform in [-scale, scale] from `rng`.
inline nn::Matrix random_matrix(nn::Index rows, nn::Index cols, std::mt19937_64& rng, float scale = 1.0f) {
  std::uniform_real_distribution<float> u(-scale, scale);
  nn::Matrix m(rows, cols);
  for (nn::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

// Sets the thread count nn/ uses (nn/threads.h) for its lifetime, then restores the previous one.
using ScopedThreads = nn::ScopedThreads;

// Runs f with `threads` threads, restoring the previous setting.
template <class F>
void with_threads(int threads, const F& f) {
  const ScopedThreads scope(threads);
  f();
}

}  // namespace posemend::test
