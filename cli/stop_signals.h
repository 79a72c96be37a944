// SIGINT and SIGTERM as a StopToken (train/stop.h) for the long commands (train, sweep): while a
// StopSignals lives, either signal sets its flag, which the library reads through token(); a
// service manager's stop is saved like Ctrl-C, with the same exit status. The default handlers
// come back when it goes out of scope (also on an exception). One per process at a time.
#pragma once

#include <atomic>
#include <csignal>

#include "train/stop.h"

namespace posemend::cli {

class StopSignals {
 public:
  StopSignals() {
    flag().store(false);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
  }
  ~StopSignals() {
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  StopToken token() const { return StopToken{&flag(), {}}; }

 private:
  // A lock-free atomic store is async-signal-safe.
  static std::atomic<bool>& flag() {
    static std::atomic<bool> f{false};
    return f;
  }
  static void on_signal(int) { flag().store(true); }
};

}  // namespace posemend::cli
