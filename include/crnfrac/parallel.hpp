#pragma once
// MPI helpers shared by every module: rank identity, rank-0 output, collective error checks.
#include <mpi.h>

#include <functional>
#include <optional>
#include <span>
#include <string>

namespace crnfrac {

// Before MPI_Init: defaults for Open MPI's shared-memory transport that suit the halo exchange,
// where the user has not set them. Halo messages of 4-32 KB every 0.1-0.2 ms go eagerly (copied
// through shared memory) instead of by rendezvous with a process_vm_readv per message, which
// cost about 10 us per exchange on a 2-core VM, 5% of a step (docs/fracture.md, Speed).
void set_mpi_transport_defaults();

int mpi_rank(MPI_Comm comm = MPI_COMM_WORLD);
int mpi_size(MPI_Comm comm = MPI_COMM_WORLD);
inline bool is_root(MPI_Comm comm = MPI_COMM_WORLD) { return mpi_rank(comm) == 0; }

// Collective: if any rank passes an error, every rank throws InputError with the message of the
// lowest such rank, so all ranks leave together and none waits in a later collective.
void raise_if_any(MPI_Comm comm, const std::optional<std::string>& local_error);

// Collective: `compute` runs on rank 0 only (serial statics, file writes) and fills `values`
// there; then every rank holds rank 0's values. An InputError thrown by `compute` is raised on
// every rank.
void compute_on_root(MPI_Comm comm, std::span<double> values, const std::function<void()>& compute);

}  // namespace crnfrac
