// Helpers of the nn/ tests: random matrices and running code with a given thread count.
#pragma once

#include <random>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "nn/tensor.h"

namespace posemend::test {

// rows x cols, entries uniform in [-scale, scale] from `rng`.
inline nn::Matrix random_matrix(nn::Index rows, nn::Index cols, std::mt19937_64& rng, float scale = 1.0f) {
  std::uniform_real_distribution<float> u(-scale, scale);
  nn::Matrix m(rows, cols);
  for (nn::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

// Sets the thread count nn/ uses (OpenMP's) for its lifetime, then restores the previous one.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads) {
#ifdef _OPENMP
    before_ = omp_get_max_threads();
    omp_set_num_threads(threads);
#else
    (void)threads;
#endif
  }
  ~ScopedThreads() {
#ifdef _OPENMP
    omp_set_num_threads(before_);
#endif
  }
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int before_ = 1;
};

// Runs f with `threads` threads, restoring the previous setting.
template <class F>
void with_threads(int threads, const F& f) {
  const ScopedThreads scope(threads);
  f();
}

}  // namespace posemend::test
