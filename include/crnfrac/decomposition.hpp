#pragma once
// Domain decomposition of a network into P strips ordered along x (the crack direction), each
// spanning the full height: METIS partitions a coarse periodic ring of x columns, so every part
// is an arc of columns (a strip) with exactly two neighbours (docs/fracture.md, "Decomposition").
#include <mpi.h>

#include <cstdint>
#include <span>
#include <vector>

#include "crnfrac/network.hpp"

namespace crnfrac {

struct StripPartition {
  int parts = 1;
  std::vector<std::int32_t> owner;        // strip (= rank) of every atom, strips numbered along x
  std::vector<std::int64_t> atoms;        // atoms per strip
  std::int64_t edge_cut = 0;              // bonds joining atoms of different strips
  double imbalance = 0.0;                 // max atoms / mean atoms - 1
  int columns = 0;                        // vertices of the column graph given to METIS
};

// Collective over `comm` (rank 0 runs METIS, the result is broadcast, so every rank holds the
// same partition). Throws InputError on every rank if the network cannot be cut into `parts`
// strips balanced within `tolerance` (a fraction of the mean).
StripPartition partition_strips(const Network& net, int parts, MPI_Comm comm, double tolerance = 0.02);

// The strips of `current` with their cuts moved so that strip r holds about `share[r]` of the
// atoms (the shares sum to 1), as LAMMPS's balance "shift" moves its cut planes: the strips keep
// their order along x and strip 0 its first column; a cut moves by whole columns of the METIS ring.
// A pure function of its arguments, so every rank computes the same partition.
StripPartition shift_strips(const Network& net, const StripPartition& current, std::span<const double> share);

}  // namespace crnfrac
