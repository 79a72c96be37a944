// nn's thread pool (nn/parallel.h): every unit runs exactly once whoever joins, exceptions reach
// the caller, nested and concurrent use run alone instead of deadlocking, and many short jobs in
// a row (the pattern of a training step) neither lose nor repeat work. And nn's thread count
// (nn/threads.h): its default is libgomp's choice, checked against libgomp itself in this
// executable (which links it through train/) with OMP_NUM_THREADS and an affinity mask set.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif
// GCC's -fopenmp links libgomp, the runtime nn's default follows; clang's links LLVM's libomp.
#if defined(_OPENMP) && defined(__GNUC__) && !defined(__clang__)
#define POSEMEND_TEST_LIBGOMP 1
#else
#define POSEMEND_TEST_LIBGOMP 0
#endif

#include "nn/parallel.h"
#include "nn/threads.h"
#include "support/nn_test_support.h"
#include "support/test_support.h"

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
  ASSERT_EQ(available_threads(), 2);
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

TEST(NnThreads, EnvironmentRuleIsLibgomps) {
  EXPECT_EQ(threads_from_environment(nullptr, 6), 6);
  EXPECT_EQ(threads_from_environment("3", 6), 3);
  EXPECT_EQ(threads_from_environment(" 3 ", 6), 3);
  EXPECT_EQ(threads_from_environment("+3", 6), 3);
  EXPECT_EQ(threads_from_environment("4,2", 6), 4);  // one value per nesting level: the first is ours
  EXPECT_EQ(threads_from_environment("4 , 2 ", 6), 4);
  EXPECT_EQ(threads_from_environment("100000", 6), 32768);  // the pool's limit
  for (const char* ignored : {"", "  ", "0", "-2", "two", "3x", "4,", "4,0", "4,x", "99999999999999999999999"})
    EXPECT_EQ(threads_from_environment(ignored, 6), 6) << "OMP_NUM_THREADS='" << ignored << "'";
}

TEST(NnThreads, SetAndScopedRestore) {
  const int before = max_threads();
  {
    const ScopedThreads three(3);
    EXPECT_EQ(max_threads(), 3);
    EXPECT_EQ(available_threads(), 3);
    {
      const ScopedThreads one(1);
      EXPECT_EQ(max_threads(), 1);
    }
    EXPECT_EQ(max_threads(), 3);
    // Process-wide: another thread sees it too.
    int seen = 0;
    std::thread([&] { seen = max_threads(); }).join();
    EXPECT_EQ(seen, 3);
  }
  EXPECT_EQ(max_threads(), before);
  EXPECT_THROW(set_threads(-1), std::invalid_argument);
  EXPECT_EQ(max_threads(), before);
  EXPECT_GE(available_cpus(), 1);
}

// In a process where nothing has set OpenMP's count (ctest runs each test alone; the test below
// runs it in children), nn's default equals what libgomp chose from the same environment.
TEST(NnThreads, DefaultIsLibgompsChoice) {
#if POSEMEND_TEST_LIBGOMP
  EXPECT_EQ(default_threads(), omp_get_max_threads());
  EXPECT_EQ(available_cpus(), omp_get_num_procs());
  std::cout << "nn default " << default_threads() << " threads, libgomp " << omp_get_max_threads() << "; CPUs "
            << available_cpus() << "\n";
#else
  GTEST_SKIP() << "not built with GCC's OpenMP: no libgomp to compare with";
#endif
}

TEST(NnThreads, DefaultFollowsOmpNumThreadsAndTheAffinityMaskAsLibgompDoes) {
  if (!POSEMEND_TEST_LIBGOMP) GTEST_SKIP() << "not built with GCC's OpenMP: no libgomp to compare with";
  using posemend::test::run_command;
  using posemend::test::shell_quote;
  const std::string self = shell_quote(std::filesystem::read_symlink("/proc/self/exe").string()) +
                           " --gtest_filter=NnThreads.DefaultIsLibgompsChoice 2>&1";
  std::vector<std::string> envs = {"env -u OMP_NUM_THREADS", "env OMP_NUM_THREADS=3", "env 'OMP_NUM_THREADS= 5,1'",
                                   "env OMP_NUM_THREADS=bogus", "env OMP_NUM_THREADS=0"};
  std::string out;
  if (run_command("command -v taskset", &out) == 0) envs.push_back("env -u OMP_NUM_THREADS taskset -c 0");
  for (const std::string& env : envs) {
    EXPECT_EQ(run_command(env + " " + self, &out), 0) << env << "\n" << out;
    EXPECT_NE(out.find("[  PASSED  ] 1 test"), std::string::npos) << env << "\n" << out;
  }
}

}  // namespace test_nn_parallel
