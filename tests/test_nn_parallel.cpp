// nn's thread pool (nn/parallel.h): every unit runs exactly once whoever joins, exceptions reach
// the caller, nested and concurrent use run alone instead of deadlocking, and many short jobs in
// a row (the pattern of a training step) neither lose nor repeat work.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "nn/parallel.h"
#include "support/nn_test_support.h"

namespace test_nn_parallel {

using namespace posemend::nn;
using namespace posemend::nn::detail;

namespace {

using WithThreads = posemend::test::ScopedThreads;

}  // namespace

TEST(NnParallel, EveryIndexRunsExactlyOnceOverManyJobs) {
  WithThreads threads(2);
  const Index n = 1000;
  std::vector<std::atomic<int>> hits(n);
  for (int job = 0; job < 2000; ++job) {
    parallel_for(n, true, [&](Index i) { hits[static_cast<std::size_t>(i)].fetch_add(1); });
  }
  for (Index i = 0; i < n; ++i) ASSERT_EQ(hits[static_cast<std::size_t>(i)].load(), 2000) << "index " << i;
}

TEST(NnParallel, WorkersJoinWhenThereAreThreads) {
  WithThreads threads(2);
  if (available_threads() < 2) GTEST_SKIP() << "built without OpenMP: one thread";
  // A job long enough that a sleeping worker wakes and joins: some units run off the caller's
  // thread (on a machine whose other core is busy this can fail only if the worker never runs
  // within ~1 s, so the loop keeps trying a few times).
  bool other_thread_seen = false;
  for (int attempt = 0; attempt < 20 && !other_thread_seen; ++attempt) {
    const std::thread::id caller = std::this_thread::get_id();
    std::atomic<bool> other{false};
    parallel_for(64, true, [&](Index) {
      if (std::this_thread::get_id() != caller) other = true;
      const auto t0 = std::chrono::steady_clock::now();
      while (std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(1)) {
      }
    });
    other_thread_seen = other;
  }
  EXPECT_TRUE(other_thread_seen);
}

TEST(NnParallel, ExceptionReachesTheCallerAfterTheJob) {
  WithThreads threads(2);
  std::atomic<int> ran{0};
  EXPECT_THROW(parallel_for(100, true,
                            [&](Index i) {
                              ran.fetch_add(1);
                              if (i == 37) throw std::runtime_error("unit 37");
                            }),
               std::runtime_error);
  EXPECT_GE(ran.load(), 1);
  // The pool is usable afterwards.
  std::atomic<Index> sum{0};
  parallel_for(100, true, [&](Index i) { sum.fetch_add(i); });
  EXPECT_EQ(sum.load(), 4950);
}

TEST(NnParallel, NestedUseRunsOnTheCallingThread) {
  WithThreads threads(2);
  std::atomic<int> inner_total{0};
  std::atomic<bool> inner_saw_one_thread{true};
  parallel_for(8, true, [&](Index) {
    if (available_threads() != 1) inner_saw_one_thread = false;
    const std::thread::id me = std::this_thread::get_id();
    parallel_for(10, true, [&](Index) {
      if (std::this_thread::get_id() != me) inner_saw_one_thread = false;
      inner_total.fetch_add(1);
    });
  });
  EXPECT_TRUE(inner_saw_one_thread.load());
  EXPECT_EQ(inner_total.load(), 80);
}

TEST(NnParallel, TwoApplicationThreadsAtOnceBothFinish) {
  WithThreads threads(2);
  std::vector<long> totals(2, 0);
  auto work = [&](int who) {
    for (int job = 0; job < 500; ++job) {
      std::atomic<long> sum{0};
      parallel_for(256, true, [&](Index i) { sum.fetch_add(i); });
      totals[static_cast<std::size_t>(who)] += sum.load();
    }
  };
  std::thread a(work, 0), b(work, 1);
  a.join();
  b.join();
  EXPECT_EQ(totals[0], 500L * 32640);
  EXPECT_EQ(totals[1], 500L * 32640);
}

TEST(NnParallel, SerialWhenNotParallelOrOneThread) {
  WithThreads threads(1);
  std::vector<Index> order;
  parallel_for(5, true, [&](Index i) { order.push_back(i); });  // no lock needed: one thread
  EXPECT_EQ(order, (std::vector<Index>{0, 1, 2, 3, 4}));
}

}  // namespace test_nn_parallel
