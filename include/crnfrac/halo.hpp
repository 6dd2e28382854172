#pragma once
// What one rank holds of the network (its strip's atoms plus ghost atoms two bonds deep, and
// every bond that acts on an owned atom, alone or in an angle) and the non-blocking halo
// exchange that keeps the ghosts' positions and velocities bitwise equal to their owners' copies.
#include <mpi.h>

#include <cstdint>
#include <span>
#include <vector>

#include "crnfrac/decomposition.hpp"

namespace crnfrac {

struct LocalDomain {
  int rank = 0;
  int ranks = 1;
  std::int32_t owned = 0;                  // local atoms [0, owned) are owned, the rest are ghosts
  std::int32_t near_ghosts = 0;            // ghosts [owned, owned + near_ghosts) are bonded to an owned atom
  // Global index of every local atom: owned atoms bonded only to owned atoms, owned atoms bonded
  // to a ghost, ghosts bonded to an owned atom, the other ghosts; each part in memory order (halo.cpp).
  std::vector<std::int32_t> global_atom;
  std::vector<std::int32_t> global_bond;   // ascending global indices of the bonds held here
  struct Neighbour {
    int rank = 0;
    std::vector<std::int32_t> send;  // owned local atoms the neighbour holds as ghosts
    std::vector<std::int32_t> recv;  // ghost local atoms owned by the neighbour
  };
  std::vector<Neighbour> neighbours;       // ascending rank

  std::int32_t ghosts() const { return static_cast<std::int32_t>(global_atom.size()) - owned; }
};

// What strip `strip` of `partition` holds; a pure function of its arguments. Throws InputError if
// the strip would need ghosts from a strip other than its two neighbours (the strips are then
// narrower than the two-bond ghost depth).
LocalDomain build_strip_domain(const Network& net, const std::vector<Angle>& angles, const StripPartition& partition,
                               int strip);
// Collective: this rank's strip of a partition into as many strips as `comm` has ranks, the
// InputError of any rank thrown on every rank.
LocalDomain build_local_domain(const Network& net, const std::vector<Angle>& angles, const StripPartition& partition,
                               MPI_Comm comm);

// Sends the owned entries of `fields` that neighbours hold as ghosts and receives the ghost
// entries, all fields in one message per neighbour (MPI_Isend/MPI_Irecv). start() posts the
// messages and finish() waits and writes the ghosts, so work on owned atoms can go in between.
class HaloExchange {
public:
  HaloExchange(const LocalDomain& domain, MPI_Comm comm);
  ~HaloExchange();  // completes a pending exchange
  HaloExchange(const HaloExchange&) = delete;
  HaloExchange& operator=(const HaloExchange&) = delete;

  void start(std::span<double* const> fields);  // the owned entries must not change until finish()
  void finish();                                // no-op without a pending exchange
  void exchange(std::span<double* const> fields) { start(fields); finish(); }

private:
  const LocalDomain& domain_;
  MPI_Comm comm_;
  std::vector<double*> fields_;  // of the pending exchange (empty: none)
  std::vector<std::vector<double>> send_buffer_, recv_buffer_;
  std::vector<MPI_Request> requests_;
};

}  // namespace crnfrac
