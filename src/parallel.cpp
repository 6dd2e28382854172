#include "crnfrac/parallel.hpp"

#include <cstdlib>
#include <vector>

#include "crnfrac/error.hpp"

namespace crnfrac {

void set_mpi_transport_defaults() {
  setenv("OMPI_MCA_btl_vader_eager_limit", "32768", 0);  // (0: an existing setting wins)
}

int mpi_rank(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}

int mpi_size(MPI_Comm comm) {
  int s = 1;
  MPI_Comm_size(comm, &s);
  return s;
}

void raise_if_any(MPI_Comm comm, const std::optional<std::string>& local_error) {
  int mine = local_error ? mpi_rank(comm) : mpi_size(comm);
  int first = 0;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == mpi_size(comm)) return;
  int length = first == mpi_rank(comm) ? static_cast<int>(local_error->size()) : 0;
  MPI_Bcast(&length, 1, MPI_INT, first, comm);
  std::string message = first == mpi_rank(comm) ? *local_error : std::string(length, ' ');
  MPI_Bcast(message.data(), length, MPI_CHAR, first, comm);
  throw InputError(message);
}

void compute_on_root(MPI_Comm comm, std::span<double> values, const std::function<void()>& compute) {
  std::optional<std::string> error;
  if (is_root(comm)) {
    try {
      compute();
    } catch (const InputError& e) {
      error = e.what();
    }
  }
  raise_if_any(comm, error);
  if (!values.empty()) MPI_Bcast(values.data(), static_cast<int>(values.size()), MPI_DOUBLE, 0, comm);
}

}  // namespace crnfrac
