#pragma once
// Dynamic load balance of the strips, as LAMMPS's fix balance with the shift style and time
// weights: every `every` steps the ranks compare their compute time since the last check; when
// the slowest is out of balance, the cuts move so that each strip's share of the atoms follows
// its rank's speed (atoms per second of compute). The trajectory does not depend on the partition
// (bitwise), so balancing changes the run time only. It pays where the ranks run at different
// speeds: cores shared with other work, as on a cloud VM, or strips of unequal cost.
#include <mpi.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "crnfrac/integrator.hpp"

namespace crnfrac {

struct BalanceOptions {
  std::int64_t every = 0;   // steps between checks (0: never)
  double threshold = 0.05;  // move when the slowest rank's compute time exceeds the mean by this fraction
};

struct Imbalance {
  std::vector<double> share;  // of the atoms per strip, proportional to its rank's speed
  int slowest = 0;            // the rank with the longest compute time
};

// Collective. The atom shares proportional to the ranks' speeds (owned atoms per second of
// `compute_seconds`), or nothing when the slowest rank is within `threshold` of the mean or the
// saving of moving, the slowest rank's excess over the mean, would not pay `move_seconds`. A
// share stays within half to twice the even share.
std::optional<Imbalance> measure_imbalance(std::int64_t owned, double compute_seconds, double threshold,
                                           double move_seconds, MPI_Comm comm);

// Keeps a run balanced: call after_step() after every step. The cuts move only when the same rank
// was the slowest, out of balance, at two checks in a row: a speed difference that lasts, not one
// interval's noise. The reference network, angles and
// frozen atoms are the Dynamics' own (held by reference: they must outlive the balancer).
class StripBalancer {
public:
  StripBalancer(const Network& net, const std::vector<Angle>& angles, std::span<const std::uint8_t> frozen,
                StripPartition partition, BalanceOptions options, MPI_Comm comm);
  // Collective. On a check step, moves `dyn` to rebalanced strips if that pays; true if it moved.
  // If a shifted strip would be too thin for its ghosts (two bonds deep), `dyn` stays as it is and
  // balancing stops.
  bool after_step(std::unique_ptr<Dynamics>& dyn);

  const StripPartition& partition() const { return partition_; }
  int moves() const { return moves_; }
  double move_seconds() const { return move_seconds_; }  // all moves together

private:
  const Network& net_;
  const std::vector<Angle>& angles_;
  std::span<const std::uint8_t> frozen_;
  StripPartition partition_;
  BalanceOptions options_;
  MPI_Comm comm_;
  double compute_at_check_ = 0.0;  // the Dynamics' compute time at the last check
  int slowest_before_ = -1;        // the slowest rank at the last check if it was out of balance
  double last_move_seconds_ = 0.0, move_seconds_ = 0.0;
  int moves_ = 0;
};

}  // namespace crnfrac
