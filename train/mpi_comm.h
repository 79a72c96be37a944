// The few MPI calls posemend makes (OpenMPI on Debian), behind one small interface so that the
// rest of train/ has no #ifdef: `sweep --runner mpi` (points spread over the ranks) and
// `train --runner mpi` (data-parallel training of one model). Built without MPI, constructing an
// MpiComm throws "this posemend was built without MPI"; mpi_built_in() says which build this is.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/enum_names.h"

namespace posemend {

// How `sweep` and `train` run: local (this process, and for a sweep with --jobs > 1 its child
// processes) or mpi (one process per MPI rank, started by mpirun).
enum class Runner { local, mpi };
inline constexpr EnumNames<Runner, 2> kRunnerNames{"runner", {"local", "mpi"}};

// True when this posemend was built with MPI (CMake found it; POSEMEND_MPI).
bool mpi_built_in();

// MPI_COMM_WORLD for the life of the object: the constructor initialises MPI, the destructor
// finalises it (one MpiComm per process). Every collective below must be called by every rank
// in the same order.
class MpiComm {
 public:
  // Throws std::runtime_error when built without MPI or when MPI cannot start.
  MpiComm();
  ~MpiComm();
  MpiComm(const MpiComm&) = delete;
  MpiComm& operator=(const MpiComm&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }

  void barrier() const;
  // values[i] := the sum over ranks of every rank's values[i], added in rank order
  // (((v0 + v1) + v2) + ...) on every rank: the same bits on every rank and in every run, which
  // MPI_Allreduce does not promise (its order is the implementation's). An allgather, then the
  // sum; in chunks, so a rank holds at most size() x 1M values at once.
  void sum_in_rank_order(float* values, std::size_t n) const;
  void sum_in_rank_order(double* values, std::size_t n) const;
  // Rank 0 gets every rank's text in rank order; the other ranks get an empty vector.
  std::vector<std::string> gather_to_root(const std::string& text) const;
  // Ends every rank of the job with `code` (a rank that failed alone would leave the others
  // waiting in a collective).
  [[noreturn]] void abort(int code) const;

 private:
  int rank_ = 0, size_ = 1;
};

}  // namespace posemend
