#include "train/mpi_comm.h"

#include <algorithm>
#include <cstdlib>
#include <stdexcept>

#ifdef POSEMEND_HAVE_MPI
// The C API only: OpenMPI's and MPICH's mpi.h pull in their deprecated C++ bindings otherwise,
// whose library (libmpi_cxx) is not linked.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace posemend {

#ifdef POSEMEND_HAVE_MPI

namespace {

void check(int status, const char* what) {
  if (status == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(status, text, &len);
  throw std::runtime_error(std::string("MPI: ") + what + " failed: " + std::string(text, static_cast<std::size_t>(len)));
}

constexpr std::size_t kChunk = std::size_t{1} << 20;

template <class T>
void sum_chunks(T* values, std::size_t n, int size, MPI_Datatype type) {
  std::vector<T> all(std::min(n, kChunk) * static_cast<std::size_t>(size));
  for (std::size_t first = 0; first < n; first += kChunk) {
    const std::size_t m = std::min(kChunk, n - first);
    check(MPI_Allgather(values + first, static_cast<int>(m), type, all.data(), static_cast<int>(m), type, MPI_COMM_WORLD), "MPI_Allgather");
    for (std::size_t i = 0; i < m; ++i) {
      T s = all[i];
      for (int r = 1; r < size; ++r) s += all[static_cast<std::size_t>(r) * m + i];
      values[first + i] = s;
    }
  }
}

}  // namespace

bool mpi_built_in() { return true; }

MpiComm::MpiComm() {
  int initialised = 0;
  check(MPI_Initialized(&initialised), "MPI_Initialized");
  if (initialised) throw std::logic_error("MpiComm: MPI is already initialised (one MpiComm per process)");
  check(MPI_Init(nullptr, nullptr), "MPI_Init");
  // Errors come back as status codes (thrown by check) instead of aborting the job silently.
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
  check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
}

MpiComm::~MpiComm() { MPI_Finalize(); }

void MpiComm::barrier() const { check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier"); }

void MpiComm::sum_in_rank_order(float* values, std::size_t n) const { sum_chunks(values, n, size_, MPI_FLOAT); }
void MpiComm::sum_in_rank_order(double* values, std::size_t n) const { sum_chunks(values, n, size_, MPI_DOUBLE); }

std::vector<std::string> MpiComm::gather_to_root(const std::string& text) const {
  const int len = static_cast<int>(text.size());
  std::vector<int> lens(static_cast<std::size_t>(size_)), offsets(static_cast<std::size_t>(size_));
  check(MPI_Gather(&len, 1, MPI_INT, lens.data(), 1, MPI_INT, 0, MPI_COMM_WORLD), "MPI_Gather");
  int total = 0;
  for (int r = 0; r < size_; ++r) {
    offsets[static_cast<std::size_t>(r)] = total;
    total += lens[static_cast<std::size_t>(r)];
  }
  std::string all(rank_ == 0 ? static_cast<std::size_t>(total) : 0, '\0');
  check(MPI_Gatherv(text.data(), len, MPI_CHAR, all.data(), lens.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD), "MPI_Gatherv");
  std::vector<std::string> out;
  if (rank_ != 0) return out;
  for (int r = 0; r < size_; ++r)
    out.push_back(all.substr(static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)]), static_cast<std::size_t>(lens[static_cast<std::size_t>(r)])));
  return out;
}

void MpiComm::abort(int code) const {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::_Exit(code);
}

#else  // built without MPI

bool mpi_built_in() { return false; }

MpiComm::MpiComm() {
  throw std::runtime_error("--runner mpi: this posemend was built without MPI (install openmpi-bin and libopenmpi-dev, "
                           "scripts/setup.sh, and configure again; CMake's POSEMEND_MPI=ON requires it)");
}
MpiComm::~MpiComm() = default;
void MpiComm::barrier() const {}
void MpiComm::sum_in_rank_order(float*, std::size_t) const {}
void MpiComm::sum_in_rank_order(double*, std::size_t) const {}
std::vector<std::string> MpiComm::gather_to_root(const std::string& text) const { return {text}; }
void MpiComm::abort(int code) const { std::_Exit(code); }

#endif

}  // namespace posemend
