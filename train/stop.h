// How a caller stops a long run (training, a sweep) without globals in the library: the trainer
// asks requested() after every batch, a sweep before every point and while its children run.
#pragma once

#include <atomic>
#include <functional>

namespace posemend {

struct StopToken {
  // The caller's own flag, which a signal handler may set (a lock-free atomic store is
  // async-signal-safe); nullptr: none.
  const std::atomic<bool>* flag = nullptr;
  // Asked as well when set (tests stop a run after N batches with a counter). Once it returns
  // true it must keep doing so, as the flag does: a stopped sweep starts no further point.
  std::function<bool()> check;

  bool requested() const { return (flag != nullptr && flag->load()) || (check && check()); }
};

}  // namespace posemend
