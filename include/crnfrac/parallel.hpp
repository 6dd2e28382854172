#pragma once
// MPI helpers shared by every module: rank identity, rank-0 output, collective error checks.
#include <mpi.h>

#include <optional>
#include <string>

namespace crnfrac {

int mpi_rank(MPI_Comm comm = MPI_COMM_WORLD);
int mpi_size(MPI_Comm comm = MPI_COMM_WORLD);
inline bool is_root(MPI_Comm comm = MPI_COMM_WORLD) { return mpi_rank(comm) == 0; }

// Collective: if any rank passes an error, every rank throws InputError with the message of the
// lowest such rank, so all ranks leave together and none waits in a later collective.
void raise_if_any(MPI_Comm comm, const std::optional<std::string>& local_error);

}  // namespace crnfrac
