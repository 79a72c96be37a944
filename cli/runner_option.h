// --runner local|mpi of `train` and `sweep` (train/mpi_comm.h), and how a command runs its work
// on every MPI rank.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

#include "cli/commands.h"
#include "train/mpi_comm.h"

namespace posemend::cli {

// The --runner option (default local); an unknown value is a usage error listing the valid ones,
// and so is the local runner in a process that mpirun started as one of several ranks (each
// would train the whole thing into the same folder).
inline Runner runner_option(const Args& a) {
  Runner r = Runner::local;
  try {
    if (a.has("--runner")) r = kRunnerNames.parse(a.get("--runner"));
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--runner: ") + e.what());
  }
  const char* ranks = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (r == Runner::local && ranks != nullptr && std::atoi(ranks) > 1)
    throw UsageError(std::string("started by mpirun as one of ") + ranks + " ranks: give --runner mpi (the local runner would run on every rank)");
  return r;
}

// f() on this rank. An error on one rank of several would leave the others waiting in a
// collective: it is printed with the rank and the whole job aborted (exit status 1); alone, it
// propagates as usual.
template <class F>
auto run_on_every_rank(const MpiComm& comm, const char* command, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const std::exception& e) {
    if (comm.size() == 1) throw;
    std::fprintf(stderr, "posemend %s (MPI rank %d of %d): %s\n", command, comm.rank(), comm.size(), e.what());
    std::fflush(stderr);
    comm.abort(1);
  }
}

}  // namespace posemend::cli
