// How many threads nn/ uses: a setting of its own, for the whole process.
//
// nn runs its work on its own pool (nn/parallel.h) and does not use OpenMP, so that the runtime
// built on it (libposemend, issue 14) needs no OpenMP library beside it. Its default is what a
// program linked with libgomp got from omp_get_max_threads() when nn took OpenMP's count, so a
// user's OMP_NUM_THREADS keeps working. The offline code that has OpenMP loops of its own
// (train/prepare.cpp) keeps OpenMP's count for those; train sets this one from its config's
// "threads".
#pragma once

namespace posemend::nn {

// The thread count nn's products and parallel passes use for work started now: set_threads()'s
// value, else default_threads(). At least 1.
int max_threads();

// Sets the count for the whole process (every thread's later nn calls; work already running keeps
// the count it started with). 0 returns to default_threads(). A negative count is a programmer's
// error: std::invalid_argument naming it. Thread-safe.
void set_threads(int threads);

// libgomp's choice at start-up: the first value of OMP_NUM_THREADS when the variable is a list of
// positive integers ("4" or "4,2": 4), else available_cpus(). An invalid value is ignored, as
// libgomp ignores it (a library must not fail over its host's environment). Read once, at the
// first call; at most 32768.
int default_threads();

// The CPUs this process may run on, libgomp's omp_get_num_procs(): the count of its affinity mask
// on Linux (so `taskset -c 0` gives 1), std::thread::hardware_concurrency() elsewhere; at least 1.
int available_cpus();

// Sets the count for its lifetime, then restores the previous setting (a default stays the
// default). Scopes nest; they are process-wide, like set_threads().
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads);
  ~ScopedThreads();
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int previous_;  // set_threads()'s value before: 0 for the default
};

namespace detail {

// default_threads()'s rule on given inputs (tested without changing the process's environment):
// omp_num_threads is OMP_NUM_THREADS's value or nullptr when it is unset.
int threads_from_environment(const char* omp_num_threads, int cpus);

}  // namespace detail

}  // namespace posemend::nn
