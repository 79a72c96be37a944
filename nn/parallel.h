// Internal: how nn/ runs work on several threads.
//
// The thread count is nn's own setting (nn/threads.h: nn::set_threads; by default what libgomp
// would choose, OMP_NUM_THREADS or the CPUs; the train config's "threads" sets it), and the
// threads are nn's own small pool. nn uses no OpenMP (so libposemend needs no OpenMP library):
//  - A waiting worker spins for about 50 microseconds and then sleeps (a futex). libgomp's
//    default spins for far longer, and on a 2-core machine whose other core is busy that made two
//    threads ~8x slower than one (measured in benchmarks/bench_train_vs_torch.cpp when nn ran
//    OpenMP regions); OMP_WAIT_POLICY=PASSIVE fixed it but had to be set by the user.
//  - Work is claimed, not assigned: the caller and the workers take units from a shared counter,
//    and the caller never waits for a worker that has not started. A worker that is not scheduled
//    in time (the machine is shared) costs nothing: the caller does its share.
//  - Which thread runs a unit changes no bits: every use computes each output element in one
//    unit, in a fixed order. Results are the same for any thread count.
// Nested use (a unit that calls nn again) runs on the calling thread alone. Two application
// threads using nn at once (the caller's own threads, or an OpenMP team of the offline code) are
// safe: one of them gets the pool, the others run alone.
#pragma once

#include <functional>

#include "nn/index.h"

namespace posemend::nn::detail {

// The threads nn may use for work started on this thread now: 1 inside a team,
// else nn::max_threads() (nn/threads.h).
int available_threads();

// Runs body() on the calling thread and on up to threads - 1 pool workers that
// join before the caller's own call returns; returns when every call that
// started has returned. body must claim its work itself (e.g. from an atomic
// counter) so that the work is done whoever joins. The first exception thrown
// by any call is rethrown here (after all calls have returned).
void run_team(int threads, const std::function<void()> &body);

// Calls f(i) for every i in [0, n) exactly once, over available_threads()
// threads when `parallel` (and n > 1), else in order on the calling thread.
void parallel_for_impl(Index n, const std::function<void(Index)> &f);

template <class F>
void parallel_for(Index n, bool parallel, const F &f) {
  if (parallel && n > 1 && available_threads() > 1) {
    parallel_for_impl(n, std::function<void(Index)>(std::cref(f)));
    return;
  }
  for (Index i = 0; i < n; ++i) f(i);
}

// Worth handing to the pool: enough elements that waking a worker (~ a few
// microseconds) is hidden.
inline bool worth_threads(Index elements) { return elements >= 32768; }

}  // namespace posemend::nn::detail
