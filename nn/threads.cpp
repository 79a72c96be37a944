// nn's thread count (nn/threads.h): its own setting, with libgomp's default.
#include "nn/threads.h"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <thread>

#if defined(__linux__)
#include <sched.h>
#endif

namespace posemend::nn {

namespace {

// The pool's own limit (nn/parallel.cpp: 0x7FFF workers beside the caller).
constexpr int kMaxThreads = 32768;

// set_threads()'s value; 0: the default.
std::atomic<int> g_threads{0};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r'; }

}  // namespace

// As libgomp's parse of OMP_NUM_THREADS (libgomp/env.c, parse_unsigned_long_list): spaces, then
// a positive integer (strtoul's optional '+'), spaces; more of them after commas. Anything else,
// 0, or a value out of range makes the whole variable invalid, and then it is ignored.
int detail::threads_from_environment(const char* omp_num_threads, int cpus) {
  if (omp_num_threads == nullptr) return cpus;
  const std::string_view text(omp_num_threads);
  std::size_t at = 0;
  unsigned long first = 0;
  for (bool is_first = true;; is_first = false) {
    while (at < text.size() && is_space(text[at])) ++at;
    if (at < text.size() && text[at] == '+') ++at;
    unsigned long value = 0;
    const auto [end, error] = std::from_chars(text.data() + at, text.data() + text.size(), value);
    if (error != std::errc() || value == 0) return cpus;
    if (is_first) first = value;
    at = static_cast<std::size_t>(end - text.data());
    while (at < text.size() && is_space(text[at])) ++at;
    if (at == text.size()) break;
    if (text[at] != ',') return cpus;
    ++at;
  }
  return static_cast<int>(std::min<unsigned long>(first, kMaxThreads));
}

int available_cpus() {
#if defined(__linux__)
  // libgomp counts the affinity mask of the process at start-up (gomp_init_num_threads); a mask
  // wider than cpu_set_t's 1024 CPUs fails here and falls back to the count below.
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) {
    const int n = CPU_COUNT(&set);
    if (n > 0) return std::min(n, kMaxThreads);
  }
#endif
  const unsigned n = std::thread::hardware_concurrency();
  return n > 0 ? static_cast<int>(std::min<unsigned>(n, kMaxThreads)) : 1;
}

int default_threads() {
  static const int threads = detail::threads_from_environment(std::getenv("OMP_NUM_THREADS"), available_cpus());
  return threads;
}

int max_threads() {
  const int threads = g_threads.load(std::memory_order_relaxed);
  return threads > 0 ? threads : default_threads();
}

void set_threads(int threads) {
  if (threads < 0) {
    throw std::invalid_argument("nn::set_threads(" + std::to_string(threads) +
                                "): expected a positive thread count, or 0 for the default");
  }
  g_threads.store(std::min(threads, kMaxThreads), std::memory_order_relaxed);
}

ScopedThreads::ScopedThreads(int threads) : previous_(g_threads.load(std::memory_order_relaxed)) { set_threads(threads); }

ScopedThreads::~ScopedThreads() { g_threads.store(previous_, std::memory_order_relaxed); }

}  // namespace posemend::nn
