// nn's thread pool (see nn/parallel.h for what it promises).
//
// One job at a time. The job's state is one 64-bit word:
//   bits 32-63  the job's number (generation)
//   bit  31     closed: the caller has finished its own call; no worker may
//   join any more bits 16-30  how many workers may join bits 0-15   how many
//   workers are inside the body now
// A worker wakes on a new generation, joins by incrementing the active count
// with a compare-exchange (only while the job is that generation, open and not
// full), runs the body, and leaves by decrementing it. The caller publishes the
// job, runs the body itself, closes the job and waits until the active count is
// 0: it never waits for a worker that did not join, so a worker that wakes late
// (or never, e.g. in a forked child) costs nothing.
#include "nn/parallel.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>

#include "nn/threads.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace posemend::nn::detail {

namespace {

thread_local bool tl_in_team = false;

void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#endif
}

// How long a waiting thread spins before it sleeps. Long enough to bridge the
// gaps between the parallel passes of one training step (a few microseconds of
// serial work), short enough that a busy machine loses little to spinning.
constexpr std::chrono::microseconds kSpin{50};

template <class Pred>
bool spin_until(const Pred &done) {
  const auto t0 = std::chrono::steady_clock::now();
  for (unsigned i = 1;; ++i) {
    if (done()) return true;
    cpu_relax();
    if ((i & 63u) == 0 && std::chrono::steady_clock::now() - t0 > kSpin) return done();
  }
}

constexpr std::uint64_t kActiveMask = 0xFFFFu;
constexpr std::uint64_t kClosed = std::uint64_t{1} << 31;
constexpr int kMaxWorkers = 0x7FFF;

std::uint64_t job_word(std::uint32_t generation, int max_workers) {
  return (std::uint64_t{generation} << 32) | (static_cast<std::uint64_t>(max_workers) << 16);
}

class Pool {
 public:
  // Never destroyed: sleeping workers are simply ended with the process.
  static Pool &instance() {
    static Pool *pool = new Pool();
    return *pool;
  }

  void run(int threads, const std::function<void()> &body) {
    std::unique_lock<std::mutex> use(use_, std::try_to_lock);
    const int workers = std::min(threads - 1, kMaxWorkers);
    if (!use.owns_lock() || workers < 1) {
      run_alone(body);
      return;
    }
    ensure_workers(workers);
    body_ = &body;
    error_ = nullptr;
    const std::uint32_t generation = ++jobs_;
    state_.store(job_word(generation, workers), std::memory_order_release);
    generation_.store(generation, std::memory_order_release);
    generation_.notify_all();

    run_body(body);

    std::uint64_t s = state_.fetch_or(kClosed, std::memory_order_acq_rel) | kClosed;
    if ((s & kActiveMask) != 0) {
      spin_until([&] { return (state_.load(std::memory_order_acquire) & kActiveMask) == 0; });
      for (s = state_.load(std::memory_order_acquire); (s & kActiveMask) != 0;
           s = state_.load(std::memory_order_acquire)) {
        state_.wait(s, std::memory_order_acquire);
      }
    }
    body_ = nullptr;
    if (error_) {
      std::exception_ptr e = error_;
      error_ = nullptr;
      std::rethrow_exception(e);
    }
  }

 private:
  Pool() = default;

  static void run_alone(const std::function<void()> &body) {
    const bool outer = tl_in_team;
    tl_in_team = true;
    try {
      body();
    } catch (...) {
      tl_in_team = outer;
      throw;
    }
    tl_in_team = outer;
  }

  // The body on this thread; an exception is kept (the first one) for the
  // caller.
  void run_body(const std::function<void()> &body) {
    tl_in_team = true;
    try {
      body();
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex_);
      if (!error_) error_ = std::current_exception();
    }
    tl_in_team = false;
  }

  // Starts workers up to n. If the system refuses a thread, the pool stays as large as it is
  // (a job never needs its workers: the caller does what nobody else takes).
  void ensure_workers(int n) {
    std::lock_guard<std::mutex> lock(grow_);
    if (cannot_grow_) return;
    try {
      for (; started_ < n; ++started_) std::thread([this] { worker(); }).detach();
    } catch (const std::system_error&) {
      cannot_grow_ = true;
    }
  }

  void worker() {
    tl_in_team = true;  // permanently: anything a body calls runs on this thread alone
    std::uint32_t seen = 0;
    for (;;) {
      const std::uint32_t generation = generation_.load(std::memory_order_acquire);
      if (generation == seen) {
        if (!spin_until([&] { return generation_.load(std::memory_order_acquire) != seen; })) {
          generation_.wait(seen, std::memory_order_acquire);
        }
        continue;
      }
      seen = generation;
      std::uint64_t s = state_.load(std::memory_order_acquire);
      bool joined = false;
      while ((s >> 32) == generation && (s & kClosed) == 0 && (s & kActiveMask) < ((s >> 16) & kMaxWorkers)) {
        if (state_.compare_exchange_weak(s, s + 1, std::memory_order_acq_rel, std::memory_order_acquire)) {
          joined = true;
          break;
        }
      }
      if (!joined) continue;
      try {
        (*body_)();
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex_);
        if (!error_) error_ = std::current_exception();
      }
      const std::uint64_t after = state_.fetch_sub(1, std::memory_order_acq_rel) - 1;
      if ((after & kActiveMask) == 0 && (after & kClosed) != 0) state_.notify_all();
    }
  }

  std::mutex use_;   // held by the caller of the current job
  std::mutex grow_;  // guards started_ and cannot_grow_
  int started_ = 0;
  bool cannot_grow_ = false;
  std::uint32_t jobs_ = 0;  // generations handed out (under use_)
  std::atomic<std::uint32_t> generation_{0};
  std::atomic<std::uint64_t> state_{kClosed};
  const std::function<void()> *body_ = nullptr;  // valid while a job is open or has active workers
  std::mutex error_mutex_;
  std::exception_ptr error_;
};

}  // namespace

int available_threads() {
  if (tl_in_team) return 1;
  return max_threads();
}

void run_team(int threads, const std::function<void()> &body) {
  if (threads <= 1 || tl_in_team) {
    body();
    return;
  }
  Pool::instance().run(threads, body);
}

void parallel_for_impl(Index n, const std::function<void(Index)> &f) {
  const int threads = static_cast<int>(std::min<Index>(available_threads(), n));
  // A few claims per thread: balance without a counter access per iteration.
  const Index grain = std::max<Index>(1, n / (static_cast<Index>(threads) * 4));
  std::atomic<Index> next{0};
  run_team(threads, [&] {
    for (Index i0 = next.fetch_add(grain, std::memory_order_relaxed); i0 < n;
         i0 = next.fetch_add(grain, std::memory_order_relaxed)) {
      const Index i1 = std::min(n, i0 + grain);
      for (Index i = i0; i < i1; ++i) f(i);
    }
  });
}

}  // namespace posemend::nn::detail
